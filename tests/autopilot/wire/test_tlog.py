"""TlogWriter: the standard tlog format, flushing, and what pymavlink tools read back."""

from __future__ import annotations

import os
import shutil
import signal
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from processes import ROOT

from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import MavLink, mavlink
from autopilot.wire.tlog_writer import TlogWriter


def _packets(n: int) -> list[bytes]:
    mav = mavlink.MAVLink(None, 1, 1)
    out = []
    for i in range(n):
        msg = mavlink.MAVLink_attitude_message(i, 0.01 * i, -0.02 * i, 0.5, 0.1, 0.2, 0.3)
        out.append(bytes(msg.pack(mav)))
        mav.seq = (mav.seq + 1) % 256
    return out


def _read_tlog(path: Path) -> list:
    from pymavlink import mavutil
    conn = mavutil.mavlink_connection(str(path))
    msgs = []
    while (m := conn.recv_msg()) is not None:
        if m.get_type() != "BAD_DATA":
            msgs.append(m)
    conn.close()
    return msgs


def _mavlogdump() -> list[str]:
    """The installed mavlogdump.py script (fallback: the module it comes from)."""
    script = shutil.which("mavlogdump.py")
    return [script] if script else [sys.executable, "-m", "pymavlink.tools.mavlogdump"]


def _wait_for(cond, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.01)
    return cond()


def test_records_are_timestamp_plus_packet(tmp_path: Path) -> None:
    path = tmp_path / "a.tlog"
    pkts = _packets(3)
    with TlogWriter(path) as log:
        for i, p in enumerate(pkts):
            log.write(p, timestamp=1_700_000_000.0 + i)
    data = path.read_bytes()
    offset = 0
    for i, p in enumerate(pkts):
        (usec,) = struct.unpack(">Q", data[offset:offset + 8])
        assert usec == (1_700_000_000 + i) * 1_000_000
        assert data[offset + 8:offset + 8 + len(p)] == p
        offset += 8 + len(p)
    assert offset == len(data)


def test_mavutil_reads_messages_and_timestamps(tmp_path: Path) -> None:
    path = tmp_path / "b.tlog"
    with TlogWriter(path) as log:
        for i, p in enumerate(_packets(20)):
            log.write(p, timestamp=1_700_000_000.0 + 0.5 * i)
    msgs = _read_tlog(path)
    assert [m.time_boot_ms for m in msgs] == list(range(20))
    assert msgs[3]._timestamp == pytest.approx(1_700_000_001.5, abs=1e-5)


@pytest.mark.process
def test_mavlogdump_reads_it(tmp_path: Path) -> None:
    path = tmp_path / "c.tlog"
    with TlogWriter(path) as log:
        for p in _packets(25):
            log.write(p)
    res = subprocess.run(_mavlogdump() + [str(path)], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr
    lines = [ln for ln in res.stdout.splitlines() if "ATTITUDE" in ln]
    assert len(lines) == 25
    assert "Traceback" not in res.stderr


def test_write_flushes_after_interval(tmp_path: Path) -> None:
    now = [100.0]
    path = tmp_path / "d.tlog"
    log = TlogWriter(path, flush_interval=0.5, clock=lambda: now[0])
    pkts = _packets(2)
    log.write(pkts[0])
    assert path.stat().st_size == 0  # buffered: interval not over yet
    now[0] += 0.5
    log.write(pkts[1])
    assert path.stat().st_size == 2 * 8 + len(pkts[0]) + len(pkts[1])
    log.close()


def test_close_is_idempotent_and_later_writes_ignored(tmp_path: Path) -> None:
    path = tmp_path / "e.tlog"
    log = TlogWriter(path)
    log.write(_packets(1)[0])
    log.close()
    log.close()
    log.write(_packets(1)[0])
    assert len(_read_tlog(path)) == 1


def _child(script: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-c", textwrap.dedent(script)], env=env,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


@pytest.mark.process
def test_normal_exit_without_close_loses_nothing(tmp_path: Path) -> None:
    path = tmp_path / "f.tlog"
    proc = _child(f"""
        from autopilot.wire.tlog_writer import TlogWriter
        from autopilot.wire.endpoint import mavlink
        def _packets(n):
            mav = mavlink.MAVLink(None, 1, 1)
            return [mavlink.MAVLink_attitude_message(i, 0, 0, 0, 0, 0, 0).pack(mav)
                    for i in range(n)]
        log = TlogWriter({str(path)!r}, flush_interval=3600)
        for p in _packets(300):
            log.write(p)
    """)
    assert proc.wait(timeout=60) == 0
    assert len(_read_tlog(path)) == 300


@pytest.mark.process
def test_idle_buffer_is_flushed_before_a_kill(tmp_path: Path) -> None:
    """A writer that goes idle gets its buffer to the OS, so SIGKILL then loses nothing."""
    path = tmp_path / "g.tlog"
    proc = _child(f"""
        import sys
        from autopilot.wire.tlog_writer import TlogWriter
        from autopilot.wire.endpoint import mavlink
        def _packets(n):
            mav = mavlink.MAVLink(None, 1, 1)
            return [mavlink.MAVLink_attitude_message(i, 0, 0, 0, 0, 0, 0).pack(mav)
                    for i in range(n)]
        log = TlogWriter({str(path)!r}, flush_interval=0.5)
        for p in _packets(40):
            log.write(p)
        print("written", flush=True)
        sys.stdin.read()   # idle until killed
    """)
    try:
        assert proc.stdout.readline().strip() == "written"
        assert _wait_for(lambda: path.stat().st_size > 0)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert len(_read_tlog(path)) == 40


@pytest.mark.process
def test_link_logs_both_directions_but_never_setup_signing(tmp_path: Path) -> None:
    port = free_udp_port()
    log = TlogWriter(tmp_path / "h.tlog")
    server = MavLink(f"udpin:127.0.0.1:{port}", 1, 1, tlog=log)
    client = MavLink(f"udpout:127.0.0.1:{port}", 1, 191)
    try:
        client.send(client.mav.heartbeat_encode(mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                                mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))
        assert server.recv_match("HEARTBEAT", timeout=5) is not None
        server.send(server.mav.attitude_encode(42, 0.1, 0.2, 0.3, 0, 0, 0))
        server.send(server.mav.setup_signing_encode(1, 1, bytes(32), 0))
        assert client.recv_match("ATTITUDE", timeout=5) is not None
    finally:
        server.close()
        client.close()
        log.close()
    types = [m.get_type() for m in _read_tlog(tmp_path / "h.tlog")]
    assert types == ["HEARTBEAT", "ATTITUDE"]
    assert server.packets_in == 1 and server.packets_out == 2
