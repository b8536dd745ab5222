"""Reading flight logs: our tlogs, damaged tlogs, foreign tlogs, DataFlash .bin and PX4 .ulg.

Damage is made from a real ``dualduct sim`` run (a separate process) with a seeded RNG: a cut
inside a packet and garbage spliced in, both inside and between records.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from processes import packet_offsets, shared_log
from pymavlink import DFReader, mavutil

from autopilot.logs import LogError, read_log, scan_tlog


def test_our_tlog_reads_like_pymavlink_and_pairs_states(flown_run):
    path = flown_run / "autopilot.tlog"
    data = read_log(path)
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    types = []
    while (m := conn.recv_msg()) is not None:
        types.append(m.get_type())
    assert [m.get_type() for _, m, _ in scan_tlog(path)[0]] == types
    assert data.kind == "tlog" and data.paired and not data.damage.damaged
    # one state per attitude, with the latest position (PX4's at 100 Hz, a fraction of them)
    assert len(data.states) == types.count("ATTITUDE") > types.count("LOCAL_POSITION_NED") > 0
    assert np.all(np.diff(data.states.t) > 0)
    assert data.commands is not None and data.commands.profile == "actuator-target"
    assert len(data.commands) == types.count("SET_ACTUATOR_CONTROL_TARGET")
    assert data.step_keys is not None and len(data.step_keys) == types.count(
        "POSITION_TARGET_LOCAL_NED")
    assert data.targets is not None and len(data.targets) == len(data.step_keys)
    # the pitched hold shows in the logged reference and the state
    assert math.degrees(data.targets.attitude[:, 1].max()) == pytest.approx(10.0, abs=1e-4)
    assert math.degrees(data.states.attitude[:, 1].max()) == pytest.approx(10.0, abs=1.0)


def test_log_cut_inside_a_packet_keeps_every_whole_record_before_the_cut(flown_run, tmp_path):
    path = flown_run / "autopilot.tlog"
    full, _ = scan_tlog(path)
    offsets = packet_offsets(path)
    k = len(offsets) // 2
    cut = offsets[k] + 8 + 5  # 5 bytes into the k-th packet
    damaged = tmp_path / "cut.tlog"
    damaged.write_bytes(path.read_bytes()[:cut])
    records, damage = scan_tlog(damaged)
    assert [raw for _, _, raw in records] == [raw for _, _, raw in full[:k]]
    assert damage.truncated_bytes == 13 and damage.skipped_bytes == 0
    data = read_log(damaged)
    assert 0 < len(data.states) < len(read_log(path).states)


def test_garbage_spliced_in_is_skipped_and_counted(flown_run, tmp_path):
    path = flown_run / "autopilot.tlog"
    blob = path.read_bytes()
    full, _ = scan_tlog(path)
    offsets = packet_offsets(path)
    rng = np.random.default_rng(5)
    # garbage between two records, inside a packet, and inside a timestamp
    at = sorted([offsets[1000], offsets[3000] + 8 + 7, offsets[5000] + 3])
    sizes = [300, 1000, 17]
    pieces, last = [], 0
    for a, n in zip(at, sizes, strict=True):
        pieces += [blob[last:a], rng.integers(0, 256, n, dtype=np.uint8).tobytes()]
        last = a
    pieces.append(blob[last:])
    damaged = tmp_path / "garbage.tlog"
    damaged.write_bytes(b"".join(pieces))
    records, damage = scan_tlog(damaged)
    assert damage.skipped_regions == 3 and damage.truncated_bytes == 0
    assert damage.skipped_bytes >= sum(sizes)
    got = [raw for _, _, raw in records]
    want = [raw for _, _, raw in full]
    # only the two records the garbage broke are lost; order and content of the rest kept
    assert len(want) - len(got) == 2
    lost = {3000, 5000}
    assert got == [r for i, r in enumerate(want) if i not in lost]
    assert read_log(damaged).damage.describe().startswith("skipped")


def test_foreign_mavlink1_tlog_gives_the_states_the_autopilot_would_assemble():
    """Its ATTITUDE and LOCAL_POSITION_NED are stamped apart: the latest position within
    0.1 s of each attitude, as in flight (StateAssembler), not interpolation."""
    data = read_log(shared_log("uavlogviewer_vtol.tlog"))
    assert data.kind == "tlog" and data.paired
    assert 800 <= len(data.states) <= 888
    assert data.commands is None and data.step_keys is None
    assert np.isfinite(data.states.position).all()
    assert np.all(np.abs(data.states.attitude) <= math.pi + 1e-9)


def test_tlog_without_local_position_names_what_is_missing():
    with pytest.raises(LogError, match="LOCAL_POSITION_NED.*GLOBAL_POSITION_INT 36"):
        read_log(shared_log("mavlink_log_tlog_data_0.tlog"))


def test_ulog_attitude_is_the_quaternion_in_zyx_euler():
    path = shared_log("pyulog_sample_px4_events.ulg")
    data = read_log(path)
    assert data.kind == "ulog" and len(data.states) > 300
    from pyulog import ULog

    va = ULog(str(path), ["vehicle_attitude"]).data_list[0].data
    w, x, y, z = (float(va[f"q[{i}]"][0]) for i in range(4))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    first = int(np.argmin(np.abs(va["timestamp"] * 1e-6 - data.states.t[0])))
    assert first == 0 or data.states.t[0] >= va["timestamp"][0] * 1e-6
    if first == 0:
        assert data.states.attitude[0, 2] == pytest.approx(yaw, abs=1e-6)
    # take-off to about 2 m: NED down reaches about -2
    assert -3.0 < data.states.position[:, 2].min() < -1.0


def test_dataflash_att_degrees_become_radians():
    path = shared_log("test.BIN")
    data = read_log(path)
    assert data.kind == "dataflash" and len(data.states) >= 10
    reader = DFReader.DFReader_binary(str(path))
    att = []
    while (m := reader.recv_msg()) is not None:
        if m.get_type() == "ATT":
            att.append((m.TimeUS * 1e-6, m.Roll, m.Pitch))
    t, roll, pitch = att[int(np.searchsorted([a[0] for a in att], data.states.t[0]))]
    assert t == pytest.approx(data.states.t[0])
    assert data.states.attitude[0, 0] == pytest.approx(math.radians(roll), abs=1e-9)
    assert data.states.attitude[0, 1] == pytest.approx(math.radians(pitch), abs=1e-9)


@pytest.mark.parametrize("content,match", [
    (b"", "empty file"),
    (bytes(np.random.default_rng(1).integers(0, 256, 4000, dtype=np.uint8)),
     "no readable MAVLink records"),
])
def test_unreadable_files_raise_one_line_errors(tmp_path, content, match):
    path = tmp_path / "bad.tlog"
    path.write_bytes(content)
    with pytest.raises(LogError, match=match) as err:
        read_log(path)
    assert "\n" not in str(err.value)


def test_too_short_log_says_so(flown_run, tmp_path):
    path = flown_run / "autopilot.tlog"
    offsets = packet_offsets(path)
    records, _ = scan_tlog(path)
    fifth = [i for i, (_, m, _) in enumerate(records) if m.get_type() == "ATTITUDE"][5]
    short = tmp_path / "short.tlog"
    short.write_bytes(path.read_bytes()[:offsets[fifth]])
    with pytest.raises(LogError, match="too short"):
        read_log(short)
