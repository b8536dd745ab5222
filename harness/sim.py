"""``dualduct sim``: the SITL as a child process, the autopilot in this one.

:func:`sim` starts ``python -m sitl`` (lockstep by default) with the mission's ``sim:`` block,
connects :func:`autopilot.flight.run.fly` to it over UDP on 127.0.0.1 and adds the SITL's exit
line to the summary. The SITL is a separate program: nothing here imports :mod:`sitl`.

The autopilot asks the SITL for its servo feedback (ACTUATOR_OUTPUT_STATUS, applied and actual
actuator states) at the control rate (its default 10 Hz is too sparse to see a servo lag
one 4 ms period), so the run's tlog carries commanded against achieved tilts for the report;
only the SITL has that feedback, so ``dualduct fly`` does not ask for it.

Link faults: with any fault set, a ``dualduct proxy`` child (:mod:`autopilot.tools.proxy`)
sits between the two and its counters go into the summary (``link_faults``). Signing: one key
file signs both sides.

A child that exits before the flight controller answers (a bad ``--gcs`` endpoint, a busy
port) ends the wait at once: :class:`StartError` carries the child's own last message.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from autopilot.flight.flight_config import FlightConfig
from autopilot.flight.run import fly, write_run_report
from autopilot.mission.schema import Mission
from autopilot.processes import spawn, stop_child
from autopilot.tools.proxy import LinkFaults, fault_flags
from autopilot.wire.addresses import free_udp_port


class StartError(RuntimeError):
    """A child (SITL or proxy) exited during start-up; the message is its own."""


def start_failure(children: dict[str, subprocess.Popen], folder: Path) -> str | None:
    """Why a child exited before the flight began (its exit code and last line), or None."""
    for name, child in children.items():
        code = child.poll()
        if code is not None:
            out = last_line(folder / f"{name}.out")
            return f"{name} exited during start-up (code {code}): {out}"
    return None


def last_line(out: Path) -> str:
    """The last non-empty line a child wrote ('' when none)."""
    try:
        lines = out.read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return lines[-1] if lines else ""


def has_scenario(mission: Mission) -> bool:
    """True for YAML missions (``sim:`` and ``initial:`` blocks); False for imported plans."""
    return Path(mission.source).suffix in (".yaml", ".yml")


# s wall: the lockstep SITL's silence before it paces physics by the wall clock, passed to it
# and to the autopilot's telemetry watchdog (autopilot.flight.telemetry_loss.blind)
LOCKSTEP_TIMEOUT_S = 1.0


def start_sitl(mission: Mission, port: int, folder: Path, lockstep: bool,
               gcs: list[str], extra_args: list[str]) -> subprocess.Popen:
    """Start ``python -m sitl`` for the mission, streaming to 127.0.0.1:port."""
    # a YAML mission carries the SITL's scenario; imported waypoint files only the airframe
    scenario = (["--mission", mission.source] if has_scenario(mission) else
                ["--airframe", mission.airframe.source, "--seed", str(mission.seed)])
    cmd = [sys.executable, "-m", "sitl", *scenario,
           "--companion", f"udpout:127.0.0.1:{port}", "--log", str(folder),
           *(("--lockstep", "--lockstep-timeout", repr(LOCKSTEP_TIMEOUT_S)) if lockstep
             else ("--realtime",)), "--exit-with-parent", *extra_args]
    for endpoint in gcs:
        cmd += ["--gcs", endpoint]
    return spawn(cmd, folder / "sitl.out")


def start_proxy(listen_port: int, to_port: int, faults: LinkFaults, seed: int,
                folder: Path) -> subprocess.Popen:
    """Start ``dualduct proxy`` from 127.0.0.1:listen_port to 127.0.0.1:to_port."""
    cmd = [sys.executable, "-m", "autopilot", "proxy", "--listen", f"127.0.0.1:{listen_port}",
           "--to", f"127.0.0.1:{to_port}", *fault_flags(faults, seed),
           "--stats", str(folder / "proxy.json"), "--exit-with-parent"]
    return spawn(cmd, folder / "proxy.out")


def sim(mission: Mission, folder: Path, lockstep: bool, gcs: list[str], config: FlightConfig,
        progress: Callable[..., None] | None = None, sitl_args: list[str] | None = None,
        faults: LinkFaults | None = None, fault_seed: int = 0,
        signing_key_file: str | None = None, require_signed: bool = False,
        report: bool = True) -> dict[str, Any]:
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

    Raises
    ------
    StartError
        The SITL or the proxy exited before the flight controller answered (the summary is
        written first).
    """
    from autopilot.wire.signing import load_signing_key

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
    children = {"sitl": child, **({"proxy": proxy} if proxy is not None else {})}
    failed: list[str] = []

    def gone() -> str | None:
        why = start_failure(children, folder)
        if why is not None:
            failed.append(why)
        return why

    if config.servo_feedback_hz is None:
        config = dataclasses.replace(config, servo_feedback_hz=mission.controller.rate_hz)
    if lockstep:  # the telemetry watchdog on the simulator's clock
        config = dataclasses.replace(config, lockstep_timeout_s=LOCKSTEP_TIMEOUT_S)
    try:
        summary = fly(mission, f"udpin:127.0.0.1:{port}", folder, config, progress,
                      extra, signing_key=key, require_signed=require_signed,
                      report=False, peer_gone=gone)
    finally:
        stop_child(child)
        if proxy is not None:
            stop_child(proxy)
    if proxy is not None and (folder / "proxy.json").exists():
        summary["link_faults"] = json.loads((folder / "proxy.json").read_text())
    summary["sitl"] = last_line(folder / "sitl.out")
    summary["sitl_exit_code"] = child.returncode
    if report and summary.get("metrics"):
        summary["report"] = write_run_report(folder, mission)
    (folder / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    if failed:
        raise StartError(failed[0])
    return summary
