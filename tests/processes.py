"""What the process-level tests share: the repository, the environment children run in, the
``dualduct`` command, a short mission flown in SITL, the shared real logs, tlog reading and
stopping children. Fixtures built on these live in ``conftest.py``."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml
from pymavlink import mavutil

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))
# real logs of other projects, beside the clone unless DUALDUCT_SHARED_LOGS names the folder
SHARED_LOGS = Path(os.environ.get("DUALDUCT_SHARED_LOGS", ROOT.parent / "shared" / "logs"))


def dualduct(*args: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
    """Run ``python -m autopilot ARGS`` from the repository root, capturing its output."""
    return subprocess.run([sys.executable, "-m", "autopilot", *args], capture_output=True,
                          text=True, timeout=timeout, env=ENV, cwd=ROOT)


def read_tlog(path: Path) -> list[Any]:
    """Every message of a tlog, read by pymavlink's own reader."""
    log = mavutil.mavlink_connection(str(path))
    out = []
    while (m := log.recv_match()) is not None:
        out.append(m)
    return out


def stop(*procs: subprocess.Popen) -> None:
    """Kill whichever of the children still run, and reap them."""
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait()


def short_mission(tmp: Path) -> Path:
    """pitch_hover_30 shortened to take-off 2 s, 10 deg pitched hold 3 s, land 3 s."""
    data = yaml.safe_load((ROOT / "mission_files" / "pitch_hover_30.yaml").read_text())
    data["name"] = "short_hover"
    data["segments"] = [
        {"takeoff": {"altitude_m": 1.0, "duration_s": 2.0}},
        {"hold": {"position_m": [0.0, 0.0, -1.0], "attitude_deg": [0.0, 10.0, 0.0],
                  "transition_s": 1.5, "duration_s": 1.5}},
        {"land": {"duration_s": 3.0, "level_s": 1.0}},
    ]
    path = tmp / "short_hover.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def fly_short(tmp: Path, *extra: str) -> Path:
    """Fly the short mission with ``dualduct sim`` (a subprocess); returns the run folder."""
    folder = tmp / "run"
    r = dualduct("sim", str(short_mission(tmp)), "--log", str(folder), "--json", *extra,
                 timeout=120)
    assert r.returncode in (0, 1), r.stderr[-2000:]
    return folder


def shared_log(name: str) -> Path:
    """A log of ``SHARED_LOGS``; absent, the test skips, or fails in CI (CI always has it)."""
    path = SHARED_LOGS / name
    if not path.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{path} absent in CI")
        pytest.skip(f"{path} absent: the shared test logs are not beside the repository")
    return path


# the shared real logs every replay and report test goes through
SHARED_LOG_NAMES = ["uavlogviewer_vtol.tlog", "mavlink_log_tlog_data_0.tlog",
                    "pyulog_sample_px4_events.ulg", "test.BIN"]


def packet_offsets(path: Path) -> list[int]:
    """Start of every record of an intact tlog (from pymavlink's own reader)."""
    from autopilot.logs import scan_tlog

    records, damage = scan_tlog(path)
    assert not damage.damaged
    offsets, pos = [], 0
    for _, _, raw in records:
        offsets.append(pos)
        pos += 8 + len(raw)
    assert pos == path.stat().st_size
    return offsets


class Inbox:
    """What a client link received and a test has not looked at yet; ``expect`` waits for
    the next one of a type. Subclasses set ``self.client`` (a MavLink) and ``self._unseen``."""

    client: Any
    _unseen: list[Any]
    wait_s = 5.0  # s, bound of every wall-clock wait for a datagram on loopback

    def expect(self, mtype: str, cond: Callable[[Any], bool] | None = None) -> Any:
        """The first reply of ``mtype`` passing ``cond`` not returned before."""
        deadline = time.monotonic() + self.wait_s
        while True:
            for i, m in enumerate(self._unseen):
                if m.get_type() == mtype and (cond is None or cond(m)):
                    return self._unseen.pop(i)
            remaining = deadline - time.monotonic()
            assert remaining > 0, f"no {mtype}"
            self.take(self.client.recv(remaining))

    def arrivals(self, mtypes: tuple[str, ...], n: int) -> list[Any]:
        """The next ``n`` messages of any of ``mtypes``, in the order they came."""
        deadline = time.monotonic() + self.wait_s
        got: list[Any] = []
        while True:
            for m in [m for m in self._unseen if m.get_type() in mtypes][:n - len(got)]:
                self._unseen.remove(m)
                got.append(m)
            if len(got) == n:
                return got
            remaining = deadline - time.monotonic()
            assert remaining > 0, f"only {got}"
            self.take(self.client.recv(remaining))

    def take(self, msgs: list[Any]) -> None:
        """Keep newly received messages for :meth:`expect`."""
        self._unseen.extend(msgs)
