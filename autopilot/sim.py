"""``dualduct sim`` and ``dualduct fly``: fly a mission and write a run folder.

``sim`` starts the SITL as a child process (lockstep by default) with the mission's ``sim:``
block, connects the autopilot to it over UDP on 127.0.0.1 and flies; ``fly`` connects to any
MAVLink endpoint (a PX4 or ArduPilot flight controller, or a SITL started by hand). The run
folder (default ``runs/<mission>-<timestamp>/``) holds both processes' ``.tlog`` files and
``summary.json`` (metrics, acceptance verdict, versions, seed).

Link faults: with any fault set, ``sim`` puts a ``dualduct proxy`` child process
(:mod:`autopilot.proxy`) between the SITL and the autopilot and adds its counters to the
summary (``link_faults``). Signing: one key file signs both sides. On a ``udpin`` endpoint the
autopilot pins its peer to the first flight-controller HEARTBEAT, so another program that
sends to its port neither receives its stream nor redirects its commands.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from autopilot import __version__
from autopilot.flight import (
    AUTOPILOT_COMPONENT,
    Flight,
    FlightConfig,
    FlightError,
    acceptance_verdict,
    tracking_metrics,
)
from autopilot.link import MavLink, free_udp_port
from autopilot.mission import Mission
from autopilot.proxy import LinkFaults, fault_flags
from autopilot.tlog import TlogWriter
from sitl.cli import PARENT_PID_ENV

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def run_folder(mission: Mission, log_dir: str | None) -> Path:
    """The run folder: ``log_dir`` or ``runs/<mission>-<timestamp>``."""
    path = Path(log_dir) if log_dir else Path("runs") / (
        f"{mission.name}-{time.strftime('%Y%m%d-%H%M%S')}")
    path.mkdir(parents=True, exist_ok=True)
    return path


class ProgressLine:
    """A one-line live display on stderr (rewritten in place on a terminal)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self._last = 0.0

    def __call__(self, t: float, phase: str, pos_err: float, att_err: float, rho: float,
                 rtf: float) -> None:
        if not self.enabled:
            return
        line = (f"t {t:6.1f} s  {phase:9s}  pos err {pos_err * 100:6.2f} cm  att err "
                f"{att_err:5.2f} deg  rho_hat {rho:5.2f}  {rtf:5.1f}x real time")
        if self.tty:
            sys.stderr.write("\r" + line)
        elif time.monotonic() - self._last > 2.0:  # logs: a line every 2 s
            self._last = time.monotonic()
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            sys.stderr.write("\n")


def versions() -> dict[str, str]:
    import pymavlink

    return {"dualduct": __version__, "python": platform.python_version(),
            "pymavlink": getattr(pymavlink, "__version__", "unknown"),
            "numpy": np.__version__}


def fly(mission: Mission, endpoint: str, folder: Path, config: FlightConfig,
        progress: ProgressLine, extra: dict[str, Any] | None = None,
        allow_remote: bool = False, system_id: int = 1, signing_key: bytes | None = None,
        require_signed: bool = False, report: bool = True) -> tuple[int, dict]:
    """Fly ``mission`` over ``endpoint``; write ``autopilot.tlog``, ``summary.json``, a copy
    of the mission (so a shadow replay uses exactly what was flown) and the report.

    Parameters
    ----------
    signing_key : bytes, optional
        32-byte MAVLink 2 key: sign what we send.
    require_signed : bool
        With a key, drop every unsigned or badly signed packet (state included); without it
        unsigned packets are accepted.
    report : bool
        Write ``report.json`` and the plots into the run folder after the flight.
    """
    copy = folder / f"mission{Path(mission.source).suffix}"
    if Path(mission.source).resolve() != copy.resolve():
        shutil.copyfile(mission.source, copy)
    def from_fc(msg: Any) -> bool:
        return (msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == config.target_system
                and msg.get_srcComponent() == config.target_component)

    with TlogWriter(folder / "autopilot.tlog") as tlog:
        link = MavLink(endpoint, system_id, AUTOPILOT_COMPONENT, tlog=tlog,
                       allow_remote=allow_remote, name="autopilot", signing_key=signing_key,
                       allow_unsigned=None if require_signed else (lambda _msg_id: True),
                       lock_peer=from_fc)
        try:
            result = Flight(link, mission, config, progress).run()
            error = None
        except FlightError as exc:
            result, error = None, str(exc)
            if require_signed and link.rejected_signature:
                error += (f"; dropped {link.rejected_signature} unsigned or badly signed "
                          "packets (--require-signed: does the FC sign with this key?)")
        finally:
            progress.close()
            link.close()
    summary: dict[str, Any] = {
        "mission": mission.name, "mission_file": mission.source, "airframe": mission.airframe.name,
        "law": mission.controller.law, "rate_hz": mission.controller.rate_hz,
        "output": config.output, "endpoint": endpoint, "seed": mission.seed,
        "mission_copy": copy.name,
        "signing": signing_key is not None, "require_signed": require_signed,
        "versions": versions(), "run_folder": str(folder), **(extra or {}),
    }
    if result is None:
        summary.update(completed=False, reason=error, passed=False, failures=[error])
        code = EXIT_FAILED
    else:
        metrics = tracking_metrics(mission, result.log)
        passed, failures = acceptance_verdict(mission, metrics)
        passed = passed and result.completed
        if not result.completed:
            failures.append(f"flight not completed: {result.reason}")
        summary.update(
            completed=result.completed, reason=result.reason, passed=passed, failures=failures,
            metrics=metrics, acceptance={k: v for k, v in vars(mission.acceptance).items()
                                         if not isinstance(v, float) or np.isfinite(v)},
            events=result.events, rejected_state=result.rejected,
            telemetry_failsafes=result.failsafe_entries, link=result.link_stats,
            sim_time_s=result.sim_time_s, wall_time_s=result.wall_time_s,
            realtime_factor=result.sim_time_s / result.wall_time_s if result.wall_time_s else 0)
        code = EXIT_OK if passed else EXIT_FAILED
    (folder / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    if report and result is not None:
        summary["report"] = run_report(folder, mission)
        (folder / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return code, summary


def run_report(folder: Path, mission: Mission) -> dict[str, Any]:
    """``report.json`` and plots of the run's autopilot log, into the run folder."""
    from autopilot.logs import LogError
    from autopilot.report import write_report

    try:
        r = write_report(folder / "autopilot.tlog", folder, mission)
    except LogError as exc:
        return {"error": str(exc)}
    return {"file": "report.json", "plots": sorted(p.name for p in folder.glob("*.png")),
            "shadow": {k: r["shadow"][k] for k in ("compared", "max_abs_diff_wire", "match")
                       if k in r.get("shadow", {})}}


def has_scenario(mission: Mission) -> bool:
    """True for YAML missions (``sim:`` and ``initial:`` blocks); False for imported plans."""
    return Path(mission.source).suffix in (".yaml", ".yml")


def start_sitl(mission: Mission, port: int, folder: Path, lockstep: bool,
               gcs: list[str], extra_args: list[str]) -> subprocess.Popen:
    """Start ``python -m sitl`` for the mission, streaming to 127.0.0.1:port."""
    # a YAML mission carries the SITL's scenario; imported waypoint files only the airframe
    scenario = (["--mission", mission.source] if has_scenario(mission) else
                ["--airframe", mission.airframe.source, "--seed", str(mission.seed)])
    cmd = [sys.executable, "-m", "sitl", *scenario,
           "--companion", f"udpout:127.0.0.1:{port}", "--log", str(folder),
           "--lockstep" if lockstep else "--realtime", "--exit-with-parent", *extra_args]
    for endpoint in gcs:
        cmd += ["--gcs", endpoint]
    return spawn(cmd, folder / "sitl.out")


def spawn(cmd: list[str], out: Path) -> subprocess.Popen:
    """A child process writing to ``out``; it learns our pid to die with us (--exit-with-parent)."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1", PARENT_PID_ENV: str(os.getpid())}
    with open(out, "w") as f:  # the child has its own copy of the descriptor
        return subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, env=env)


def stop_child(child: subprocess.Popen) -> None:
    """Stop a child: SIGINT (it writes its summary to its .out file), then harder."""
    if child.poll() is None:
        child.send_signal(signal.SIGINT)
        try:
            child.wait(timeout=5)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def start_proxy(listen_port: int, to_port: int, faults: LinkFaults, seed: int,
                folder: Path) -> subprocess.Popen:
    """Start ``dualduct proxy`` from 127.0.0.1:listen_port to 127.0.0.1:to_port."""
    cmd = [sys.executable, "-m", "autopilot", "proxy", "--listen", f"127.0.0.1:{listen_port}",
           "--to", f"127.0.0.1:{to_port}", *fault_flags(faults, seed),
           "--stats", str(folder / "proxy.json"), "--exit-with-parent"]
    return spawn(cmd, folder / "proxy.out")


def sim(mission: Mission, folder: Path, lockstep: bool, gcs: list[str], config: FlightConfig,
        progress: ProgressLine, sitl_args: list[str] | None = None,
        faults: LinkFaults | None = None, fault_seed: int = 0,
        signing_key_file: str | None = None, require_signed: bool = False,
        report: bool = True) -> tuple[int, dict]:
    """SITL child (+ fault proxy child) + autopilot in this process; no child outlives us.

    Parameters
    ----------
    faults : LinkFaults, optional
        Link faults between the two sides (a proxy child when any is set).
    fault_seed : int
        Seed of the proxy's fault generators.
    signing_key_file : str, optional
        Key file for both sides (MAVLink 2 signing).
    require_signed : bool
        The autopilot drops unsigned packets.
    """
    from autopilot.link import load_signing_key

    key = load_signing_key(signing_key_file) if signing_key_file else None
    port = free_udp_port()
    sitl_port, proxy = port, None
    extra: dict[str, Any] = {"clock": "lockstep" if lockstep else "realtime"}
    if faults is not None and faults.active:
        sitl_port = free_udp_port()
        proxy = start_proxy(sitl_port, port, faults, fault_seed, folder)
        extra["fault_seed"] = fault_seed
    args = list(sitl_args or [])
    if signing_key_file:
        args += ["--signing-key", signing_key_file]
    child = start_sitl(mission, sitl_port, folder, lockstep, gcs, args)
    try:
        code, summary = fly(mission, f"udpin:127.0.0.1:{port}", folder, config, progress,
                            extra, signing_key=key, require_signed=require_signed,
                            report=False)
    finally:
        stop_child(child)
        if proxy is not None:
            stop_child(proxy)
    if proxy is not None and (folder / "proxy.json").exists():
        summary["link_faults"] = json.loads((folder / "proxy.json").read_text())
    sitl_out = (folder / "sitl.out").read_text(errors="replace").strip().splitlines()
    summary["sitl"] = sitl_out[-1] if sitl_out else ""
    summary["sitl_exit_code"] = child.returncode
    if report and summary.get("metrics"):
        summary["report"] = run_report(folder, mission)
    (folder / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return code, summary
