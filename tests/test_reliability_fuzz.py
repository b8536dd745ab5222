"""Fuzzing both processes' MAVLink receivers while a mission flies.

The SITL and the autopilot run as separate processes; an in-process :class:`FaultProxy`
(no faults) relays their link so the fuzzer can inject datagrams from the flight controller's
own address into the autopilot (past its peer lock, into its parser and state checks) and
into the SITL's companion port. The SITL's GCS link is fuzzed directly. Hypothesis draws the
frames (seeded, bounded count); frames are pymavlink-packed and then damaged byte-wise.
Afterwards: both processes stayed up, the mission met its acceptance, no NaN reached an
actuator, and every rejection counter equals what was sent of its kind.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st
from processes import ENV, ROOT, stop
from pymavlink import mavutil

from autopilot.tools.proxy import FaultProxy
from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import mavlink

pytestmark = pytest.mark.process  # real sockets and separate processes

M = mavlink
WAIT = 60.0  # s, bound of every wall-clock wait
EXAMPLES = 600  # fuzz frames per run (bounded; a soak raises it: DUALDUCT_FUZZ_EXAMPLES)

FC = M.MAVLink(None, srcSystem=1, srcComponent=1)  # frames "from the flight controller"
GCS = M.MAVLink(None, srcSystem=255, srcComponent=190)
BAD = [math.nan, math.inf, -math.inf]
GARBAGE = ("random", "truncated", "oversized", "bad_crc")


def _hb(mav: M.MAVLink) -> bytes:
    return M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav)


def frame(kind: str, draw: st.DataObject, to_sitl: bool) -> bytes:
    """One fuzz datagram of ``kind`` (the kinds are the counted categories)."""
    mav = GCS if to_sitl else FC
    floats = st.floats(allow_nan=True, allow_infinity=True, width=32)
    if kind == "random":
        return draw.draw(st.binary(min_size=1, max_size=300))
    if kind in ("truncated", "bad_crc", "oversized"):
        good = _hb(mav) if draw.draw(st.booleans()) else M.MAVLink_attitude_message(
            1, *draw.draw(st.lists(floats, min_size=6, max_size=6))).pack(mav)
        if kind == "truncated":
            return good[:draw.draw(st.integers(1, len(good) - 1))]
        if kind == "bad_crc":
            b = bytearray(good)
            i = draw.draw(st.integers(1, len(b) - 1))
            b[i] ^= draw.draw(st.integers(1, 255))
            return bytes(b)
        b = bytearray(good)
        b[1] = 255  # length field larger than the datagram
        return bytes(b) + draw.draw(st.binary(min_size=0, max_size=2000))
    if kind == "unknown_id":
        b = bytearray(_hb(mav))
        b[7:10] = draw.draw(st.integers(20000, 0xFFFFFF)).to_bytes(3, "little")
        return bytes(b)
    if to_sitl:
        controls = [0.2] * 6 + [0.0, 0.0]
        if kind in ("non_finite", "mav1"):
            controls[draw.draw(st.integers(0, 5))] = draw.draw(st.sampled_from(BAD))
        elif kind == "range":
            controls[draw.draw(st.integers(0, 5))] = draw.draw(st.sampled_from(
                [1.5, -2.0, 1e30, -1e30, 3.4e38]))
        target = 42 if kind == "target" else 1
        msg = M.MAVLink_set_actuator_control_target_message(0, 0, target, 1, controls)
        if kind == "flood":
            msg = M.MAVLink_command_long_message(1, 1, 31010, 0, *draw.draw(
                st.lists(floats, min_size=7, max_size=7)))
        return msg.pack(mav, force_mavlink1=kind == "mav1")
    values = draw.draw(st.lists(floats, min_size=6, max_size=6))
    if kind in ("non_finite", "mav1"):
        values[draw.draw(st.integers(0, 5))] = draw.draw(st.sampled_from(BAD))
    if kind == "flood":
        return M.MAVLink_command_long_message(1, 191, 31010, 0, *values, 0.0).pack(mav)
    src = M.MAVLink(None, srcSystem=7, srcComponent=1) if kind == "source" else mav
    ms = draw.draw(st.integers(0, 2**32 - 1))
    return M.MAVLink_attitude_message(ms, *values).pack(src, force_mavlink1=kind == "mav1")


SITL_KINDS = GARBAGE + ("unknown_id", "non_finite", "range", "target", "mav1", "flood")
PILOT_KINDS = GARBAGE + ("unknown_id", "non_finite", "source", "mav1", "flood")


def _mission(tmp_path: Path) -> Path:
    data = yaml.safe_load((ROOT / "mission_files" / "pitch_hover_30.yaml").read_text())
    path = tmp_path / "fuzzed.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_fuzzing_both_receivers_while_a_mission_flies(tmp_path):
    mission = _mission(tmp_path)
    pilot_port = free_udp_port()
    proxy = FaultProxy(("127.0.0.1", 0), ("127.0.0.1", pilot_port))
    relay = proxy.start_thread()
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.settimeout(0.2)
    foreign = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # another program on the host
    foreign.bind(("127.0.0.1", 0))
    foreign.setblocking(False)
    sitl = subprocess.Popen(
        [sys.executable, "-m", "sitl", "--mission", str(mission), "--lockstep",
         "--companion", f"udpout:127.0.0.1:{proxy.listen_address[1]}",
         "--gcs", f"udpout:127.0.0.1:{gcs.getsockname()[1]}", "--log", str(tmp_path / "sitl"),
         "--exit-with-parent"], env=ENV, cwd=tmp_path, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    pilot = subprocess.Popen(
        [sys.executable, "-m", "autopilot", "fly", str(mission), "--connect",
         f"udpin:127.0.0.1:{pilot_port}", "--log", str(tmp_path / "pilot"), "--json"],
        env=ENV, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    parser = M.MAVLink(None)
    parser.robust_parsing = True
    sent: Counter[tuple[str, str]] = Counter()
    acks = 0
    try:
        sitl_gcs = None
        deadline = time.monotonic() + WAIT
        airborne = False
        while not airborne:  # the SITL's GCS stream tells us its address and the altitude
            assert time.monotonic() < deadline, "vehicle never took off"
            try:
                data, sitl_gcs = gcs.recvfrom(65535)
            except TimeoutError:
                continue
            airborne = any(m.get_type() == "LOCAL_POSITION_NED" and m.z < -1.5
                           for m in parser.parse_buffer(data) or [])

        @seed(20240611)
        @settings(max_examples=int(os.environ.get("DUALDUCT_FUZZ_EXAMPLES", EXAMPLES)),
                  derandomize=True, database=None, deadline=None,
                  suppress_health_check=list(HealthCheck))
        @given(data=st.data())
        def fuzz(data: st.DataObject) -> None:
            to_sitl = data.draw(st.booleans())
            kinds = SITL_KINDS if to_sitl else PILOT_KINDS
            kind = data.draw(st.sampled_from(kinds))
            if to_sitl and kind in GARBAGE and data.draw(st.booleans()):
                proxy.inject("to_near", frame(kind, data, True))  # the companion port
                sent[("sitl", kind)] += 1
            elif to_sitl:
                gcs.sendto(frame(kind, data, True), sitl_gcs)
                sent[("sitl", kind)] += 1
            else:
                proxy.inject("to_far", frame(kind, data, False))
                sent[("pilot", kind)] += 1
            if sum(sent.values()) % 40 == 0:
                time.sleep(0.01)  # paced: no socket buffer overflows, so counts are exact
            if sum(sent.values()) % 100 == 0:
                foreign.sendto(_hb(FC), ("127.0.0.1", pilot_port))
                sent[("pilot", "foreign")] += 1

        fuzz()
        out, err = pilot.communicate(timeout=240)
        summary = json.loads(out)
        sitl.send_signal(signal.SIGINT)
        sitl_out, sitl_err = sitl.communicate(timeout=30)
        while True:  # COMMAND_ACKs for the flood, from the stopped SITL's GCS stream
            try:
                data = gcs.recv(65535)
            except TimeoutError:
                break
            acks += sum(1 for m in parser.parse_buffer(data) or []
                        if m.get_type() == "COMMAND_ACK" and m.command == 31010)
    finally:
        stop(pilot, sitl)
        proxy.stop()
        relay.join(5)
        proxy.close()
        gcs.close()
    # both stayed up and the mission met its acceptance
    assert pilot.returncode == 0, (summary["failures"], err[-2000:])
    assert summary["passed"] and summary["completed"]
    assert sitl.returncode == 0 and "Traceback" not in sitl_err, sitl_err[-2000:]
    assert "handler errors" not in sitl_out
    total = sum(sent.values())
    assert total >= int(os.environ.get("DUALDUCT_FUZZ_EXAMPLES", EXAMPLES))
    # the autopilot: each rejection counter equals what was sent of its kind
    link, rejected = summary["link"], summary["rejected_state"]
    assert rejected.get("non_finite", 0) == sent[("pilot", "non_finite")] + sent[("pilot", "mav1")]
    assert rejected.get("source", 0) == sent[("pilot", "source")]
    # every garbage datagram is bad data or, since unknown ids have no CRC extra to check, an
    # unknown message: the two counters together account for garbage plus unknown ids
    assert link["unknown"] >= sent[("pilot", "unknown_id")]
    assert link["bad_data"] + link["unknown"] >= sum(
        sent[("pilot", k)] for k in (*GARBAGE, "unknown_id"))
    assert link["foreign"] == sent[("pilot", "foreign")]
    with_reply = b""
    try:
        with_reply = foreign.recv(65535)
    except BlockingIOError:
        pass
    assert with_reply == b""  # the peer lock: nothing of the autopilot's stream leaked
    foreign.close()
    # the SITL: rejected commands by reason, unknown ids, bad data, ACKs for the flood
    line = sitl_out.strip().splitlines()[-1]
    counts = dict(part.rsplit(" ", 1) for part in
                  line.split("rejected ", 1)[1].split("(", 1)[1].split(")")[0].split(", ")
                  if part != "none")
    assert int(counts.get("non_finite", 0)) == sent[("sitl", "non_finite")] + sent[("sitl",
                                                                                    "mav1")]
    assert int(counts.get("range", 0)) == sent[("sitl", "range")]
    assert int(counts.get("target", 0)) == sent[("sitl", "target")]
    unknown = int(line.split("unknown ids ")[1].split(",")[0])
    assert unknown >= sent[("sitl", "unknown_id")]
    bad = int(line.split("bad data ")[1].split(",")[0])
    assert bad + unknown >= sum(sent[("sitl", k)] for k in (*GARBAGE, "unknown_id"))
    assert acks == sent[("sitl", "flood")]
    # no NaN reached an actuator: every applied output and every command sent is finite
    log = mavutil.mavlink_connection(str(tmp_path / "sitl" / "sitl.tlog"))
    outputs = 0
    while (m := log.recv_match(type=["ACTUATOR_OUTPUT_STATUS", "SERVO_OUTPUT_RAW"])) is not None:
        if m.get_type() == "ACTUATOR_OUTPUT_STATUS":
            assert all(math.isfinite(v) for v in m.actuator[:12])
            outputs += 1
        else:
            assert 0 < m.servo1_raw < 3000
    assert outputs > 100
    print(f"fuzz: {total} frames, {dict(sent)}, SITL: {line}")
