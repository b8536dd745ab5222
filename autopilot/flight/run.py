"""One flight into a run folder: ``dualduct fly`` on any MAVLink endpoint.

:func:`fly` connects to a flight controller (PX4, ArduPilot, or a SITL started by hand or by
:func:`harness.sim.sim`), flies the mission with :class:`~autopilot.flight.process.Flight`
and writes the run folder (default ``runs/<mission>-<timestamp>/``): ``autopilot.tlog``,
``summary.json`` (metrics, acceptance verdict, versions, seed), a copy of the mission flown and,
unless disabled, ``report.json`` and the plots. Run folders are created atomically
(``runs/<mission>-<timestamp>-2`` when two runs start in the same second); a ``--log`` folder
that already holds a run is refused. ``summary.json`` keeps every STATUSTEXT of the flight
controller, the firmware release it reported (``firmware_version``; ``firmware_refused`` when
the output profile cannot fly it) and, after a loss-of-control abort, ``abort``. On a ``udpin``
endpoint the autopilot pins its peer to the first flight-controller HEARTBEAT, so another
program that sends to its port neither receives its stream nor redirects its commands.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from autopilot import __version__
from autopilot.config import MAX_FILE_BYTES, ConfigError
from autopilot.flight.companion import AUTOPILOT_COMPONENT
from autopilot.flight.errors import FirmwareRefused, FlightError, SetupRefused, StartRefused
from autopilot.flight.flight_config import FlightConfig
from autopilot.flight.metrics import acceptance_verdict, tracking_metrics
from autopilot.flight.process import Flight
from autopilot.link.command_client import CommandError, CommandResult, command_name
from autopilot.mission.schema import Mission
from autopilot.wire.endpoint import MavLink
from autopilot.wire.tlog_writer import TlogWriter


def run_folder(mission: Mission, log_dir: str | None, runs: Path = Path("runs")) -> Path:
    """The run folder: ``log_dir``, or a new ``runs/<mission>-<timestamp>[-N]``.

    Raises
    ------
    ConfigError
        ``log_dir`` is a file, cannot be created, or already holds a run (``summary.json``).
    """
    if log_dir:
        path = Path(log_dir)
        if path.exists() and not path.is_dir():
            raise ConfigError("--log", "", f"{path} is a file, not a folder")
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError("--log", "", f"{path}: cannot create the run folder "
                                           f"({exc.strerror})") from None
        if (path / "summary.json").exists():
            raise ConfigError("--log", "", f"{path} already holds a run (summary.json): "
                                           "give a new folder")
        return path
    stem = f"{mission.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    try:
        runs.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(str(runs), "", f"cannot create ({exc.strerror})") from None
    for n in range(1, 1000):
        path = runs / (stem if n == 1 else f"{stem}-{n}")
        try:
            path.mkdir()  # atomic: of two runs started together exactly one gets each name
            return path
        except FileExistsError:
            continue
    raise ConfigError(str(runs), "", f"999 runs named {stem}: clean up the folder")


def copy_mission(mission: Mission, folder: Path) -> str | None:
    """Copy the mission file into the run folder (at most ``MAX_FILE_BYTES``, as loading
    allows); returns the copy's name, None when the file is gone or grew past the cap."""
    copy = folder / f"mission{Path(mission.source).suffix}"
    source = Path(mission.source)
    if source.resolve() == copy.resolve():
        return copy.name
    try:
        with open(source, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError:
        return None
    if len(data) > MAX_FILE_BYTES:
        return None
    copy.write_bytes(data)
    return copy.name


def versions() -> dict[str, str]:
    """Versions of dualduct and the libraries that shape a flight, for ``summary.json``."""
    import pymavlink

    return {"dualduct": __version__, "python": platform.python_version(),
            "pymavlink": getattr(pymavlink, "__version__", "unknown"),
            "numpy": np.__version__}


def fly(mission: Mission, endpoint: str, folder: Path, config: FlightConfig,
        progress: Callable[..., None] | None = None, extra: dict[str, Any] | None = None,
        allow_remote: bool = False, system_id: int = 1, signing_key: bytes | None = None,
        require_signed: bool = False, report: bool = True,
        peer_gone: Callable[[], str | None] | None = None) -> dict[str, Any]:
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
    peer_gone : callable, optional
        Why the flight controller cannot come, or None (see :class:`Flight`).
    """
    copy = copy_mission(mission, folder)

    def from_fc(msg: Any) -> bool:
        return (msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == config.target_system
                and msg.get_srcComponent() == config.target_component)

    with TlogWriter(folder / "autopilot.tlog") as tlog:
        link = MavLink(endpoint, system_id, AUTOPILOT_COMPONENT, tlog=tlog,
                       allow_remote=allow_remote, name="autopilot", signing_key=signing_key,
                       allow_unsigned=None if require_signed else (lambda _msg_id: True),
                       lock_peer=from_fc)
        flight = Flight(link, mission, config, progress, peer_gone)
        refusal: CommandError | None = None  # the FC refused a command: exit 2
        refused = firmware_refused = setup_refused = False
        try:
            result = flight.run()
            error = None
        except FlightError as exc:
            result, error = None, str(exc)
            if isinstance(exc.__cause__, CommandError) and \
                    exc.__cause__.result is not CommandResult.NO_ACK:
                refusal = exc.__cause__
            refused = isinstance(exc, StartRefused)
            firmware_refused = isinstance(exc, FirmwareRefused)
            setup_refused = isinstance(exc, SetupRefused)
            if require_signed and link.signing_guard.rejected:
                error += (f"; dropped {link.signing_guard.rejected} unsigned or badly signed "
                          "packets (--require-signed: does the FC sign with this key?)")
        finally:
            link.close()
    summary: dict[str, Any] = {
        "mission": mission.name, "mission_file": mission.source, "airframe": mission.airframe.name,
        "law": mission.controller.law, "rate_hz": mission.controller.rate_hz,
        "output": config.output, "endpoint": endpoint, "seed": mission.seed,
        "mission_copy": copy,
        "signing": signing_key is not None, "require_signed": require_signed,
        "versions": versions(), "run_folder": str(folder),
        # the FC's AUTOPILOT_VERSION ("PX4 1.13.3", "unknown"; None: never asked, no FC)
        "firmware_version": flight.phases.firmware.label, **(extra or {}),
    }
    if result is None:
        summary.update(completed=False, reason=error, passed=False, failures=[error],
                       events=flight.events, statustext=flight.statustext)
        if refusal is not None:
            summary["refused"] = {"command": command_name(refusal.command),
                                  "result": refusal.result.name, "fc": refusal.text,
                                  "remedy": refusal.remedy}
        if refused:
            summary["start_refused"] = True  # not flown: the mission's start pose is elsewhere
        if firmware_refused:
            summary["firmware_refused"] = True  # not armed: the output profile needs newer
        if setup_refused:
            summary["setup_refused"] = True  # not armed: a parameter of the FC to change
    else:
        metrics = tracking_metrics(mission, result.log)
        passed, failures = acceptance_verdict(mission, metrics)
        passed = passed and result.completed
        if not result.completed:
            failures.append(f"flight not completed: {result.reason}")
        if result.abort is not None:
            summary["abort"] = result.abort
        if not mission.abort.enabled:
            summary["abort_disabled"] = True  # the mission's abort: {enabled: false}
        summary.update(
            completed=result.completed, reason=result.reason, passed=passed, failures=failures,
            metrics=metrics, acceptance={k: v for k, v in vars(mission.acceptance).items()
                                         if not isinstance(v, float) or np.isfinite(v)},
            events=result.events, statustext=result.statustext, rejected_state=result.rejected,
            telemetry_failsafes=result.failsafe_entries, link=result.link_stats,
            timesync=result.timesync,
            sim_time_s=result.sim_time_s, wall_time_s=result.wall_time_s,
            realtime_factor=result.sim_time_s / result.wall_time_s if result.wall_time_s else 0)
    (folder / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    if report and result is not None:
        summary["report"] = write_run_report(folder, mission)
        (folder / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return summary


def write_run_report(folder: Path, mission: Mission) -> dict[str, Any]:
    """``report.json`` and plots of the run's autopilot log, into the run folder."""
    from autopilot.analysis.report import write_report
    from autopilot.logs import LogError

    try:
        r = write_report(folder / "autopilot.tlog", folder, mission)
    except LogError as exc:
        return {"error": str(exc)}
    return {"file": "report.json", "plots": sorted(p.name for p in folder.glob("*.png")),
            "shadow": {k: r["shadow"][k] for k in ("compared", "max_abs_diff_wire", "match")
                       if k in r.get("shadow", {})}}
