"""DataFlash logs of every ArduPilot generation, written here byte by byte, read back.

There is no old-era log among the shared real logs, so :class:`DataFlashWriter` writes them as
ArduPilot's logger did: each message ``0xA3 0x95 id`` and its packed fields, described first by
an FMT message (id 128: Type, Length, Name[4], Format[16], Columns[64]). The layouts are
ArduPilot's own, per era:

* TimeMS era (ArduCopter 3.2 and older): ATT ``IccccCC`` (``ArduCopter/Log.pde`` at 021485ff),
  GPS ``BIHBcLLeeEefI`` (TimeMS is GPS time of week, T boot time), IMU ``IffffffII``, AHR2
  ``IccCfLL``, EKF1 ``IccCffffffccc`` (``libraries/DataFlash/DataFlash.h`` of that era);
* TimeUS era: ATT ``QccccCCCC``, EKF1 / NKF1 ``QccCfffffffccc``, POS ``QLLff``
  (``libraries/DataFlash/LogStructure.h`` at 21c60dbe);
* today: ATT ``QffffffB`` in degrees (``libraries/AP_AHRS/LogStructure.h``), XKF1 with its
  core ``C``.

Each log is first read by pymavlink's DFReader (the writer is right), then by the project's
reader, replay and report with known values: centidegrees, degrees and milliseconds come out
in radians and seconds.
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from log_commands import run_cli
from processes import dualduct
from pymavlink import DFReader

from autopilot.geodesy import geodetic_to_local_ned
from autopilot.logs import LogError, read_log
from autopilot.logs.resample import increasing

# struct code of each DataFlash format character (libraries/DataFlash/DataFlash.h comment:
# c, C, e, E are int16/uint16/int32/uint32 "* 100", L an int32 latitude/longitude * 1e7)
_STRUCT = {"b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I", "f": "f", "d": "d",
           "n": "4s", "N": "16s", "Z": "64s", "c": "h", "C": "H", "e": "i", "E": "I",
           "L": "i", "M": "B", "q": "q", "Q": "Q"}
HEAD = b"\xa3\x95"  # HEAD_BYTE1, HEAD_BYTE2
FMT_ID = 128  # LOG_FORMAT_MSG

ORIGIN = (-35.3632621, 149.1652374, 584.0)  # deg, deg, m: the first GPS fix
WEEK_MS0 = 200_000_000  # GPS time of week of boot [ms] (TimeMS-era GPS TimeMS)


class DataFlashWriter:
    """A DataFlash log in memory: FMT definitions, then messages of raw field values."""

    def __init__(self) -> None:
        self.data = bytearray()
        self.layouts: dict[str, tuple[int, struct.Struct]] = {}
        self.define(FMT_ID, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")

    def define(self, msg_id: int, name: str, fmt: str, columns: str) -> None:
        """Write the FMT message of a message type."""
        body = struct.Struct("<" + "".join(_STRUCT[c] for c in fmt))
        self.layouts[name] = (msg_id, body)
        self.data += HEAD + bytes([FMT_ID]) + struct.pack(
            "<BB4s16s64s", msg_id, 3 + body.size, name.encode(), fmt.encode(),
            columns.encode())

    def write(self, name: str, *values: object) -> None:
        """Write one message (values as stored: centidegrees, 1e-7 degrees, ...)."""
        msg_id, body = self.layouts[name]
        self.data += HEAD + bytes([msg_id]) + body.pack(*values)

    def save(self, path: Path) -> Path:
        path.write_bytes(bytes(self.data))
        return path


def roll_deg(t: float) -> float:
    return 10.0 * math.sin(0.5 * t)


def pitch_deg(t: float) -> float:
    return 5.0 + 2.0 * math.cos(0.3 * t)


def yaw_deg(t: float) -> float:
    return (250.0 + 2.0 * t) % 360.0  # through 270 (-90 after wrapping)


def ned(t: float) -> tuple[float, float, float]:
    """The flight's local NED position [m] at boot time ``t`` [s] (linear: interpolation is
    exact)."""
    return 0.5 * (t - 10.0), 2.0, -3.0 - 0.1 * (t - 10.0)


def geodetic(t: float) -> tuple[float, float, float]:
    """Latitude, longitude [deg] and altitude [m] of :func:`ned` about :data:`ORIGIN`."""
    n, e, d = ned(t)
    n0, e0, d0 = ned(10.0)
    r = 6_378_137.0
    lat = ORIGIN[0] + math.degrees((n - n0) / r)
    lon = ORIGIN[1] + math.degrees((e - e0) / (r * math.cos(math.radians(ORIGIN[0]))))
    return lat, lon, ORIGIN[2] - (d - d0)


ATT_TIMES = [10.0 + 0.02 * k for k in range(1000)]  # 50 Hz, boot 10 s .. 30 s
EKF_TIMES = [10.0 + 0.1 * k for k in range(201)]  # 10 Hz
GPS_TIMES = [9.6 + 0.2 * k for k in range(103)]  # 5 Hz, the first two without a fix


def timems_log(path: Path, parts: tuple[str, ...] = ("ATT", "AHR2", "EKF1", "GPS", "IMU"),
               att_format: str = "IccccCC") -> Path:
    """A TimeMS-era (ArduCopter 3.2) log holding ``parts``; ATT angles stored as centidegrees
    (``c``/``C``: DFReader scales them, ``h``/``H``: it does not)."""
    w = DataFlashWriter()
    w.define(129, "PARM", "Nf", "Name,Value")
    w.define(130, "GPS", "BIHBcLLeeEefI",
             "Status,TimeMS,Week,NSats,HDop,Lat,Lng,RelAlt,Alt,Spd,GCrs,VZ,T")
    w.define(131, "IMU", "IffffffII", "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,ErrG,ErrA")
    w.define(138, "AHR2", "IccCfLL", "TimeMS,Roll,Pitch,Yaw,Alt,Lat,Lng")
    w.define(140, "EKF1", "IccCffffffccc", "TimeMS,Roll,Pitch,Yaw,VN,VE,VD,PN,PE,PD,GX,GY,GZ")
    w.define(1, "ATT", att_format, "TimeMS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw")
    w.write("PARM", b"LOG_BITMASK", 830.0)
    events = sorted([(t, "ATT") for t in ATT_TIMES] + [(t, "EKF1") for t in EKF_TIMES]
                    + [(t, "GPS") for t in GPS_TIMES] + [(t + 0.01, "IMU") for t in ATT_TIMES])
    for t, kind in events:
        ms = int(round(t * 1000))
        cd = (int(round(roll_deg(t) * 100)), int(round(pitch_deg(t) * 100)),
              int(round(yaw_deg(t) * 100)))
        if kind == "ATT" and "ATT" in parts:
            w.write("ATT", ms, 0, cd[0], 0, cd[1], 0, cd[2])
        if kind == "ATT" and "AHR2" in parts:  # the backup AHRS: 1 deg off in roll
            lat, lon, alt = geodetic(t)
            w.write("AHR2", ms, cd[0] + 100, cd[1], cd[2], alt, int(lat * 1e7), int(lon * 1e7))
        if kind == "EKF1" and "EKF1" in parts:
            n, e, d = ned(t)
            w.write("EKF1", ms, cd[0], cd[1], cd[2], 0.5, 0.0, -0.1, n, e, d, 0, 0, 0)
        if kind == "GPS" and "GPS" in parts:
            fix = t >= 10.0
            lat, lon, alt = geodetic(t) if fix else (0.0, 0.0, 0.0)
            w.write("GPS", 3 if fix else 1, WEEK_MS0 + ms, 1700, 10, 90, int(round(lat * 1e7)),
                    int(round(lon * 1e7)), int(round((alt - ORIGIN[2]) * 100)),
                    int(round(alt * 100)), 50, 0, -0.1, ms)
        if kind == "IMU" and "IMU" in parts:
            w.write("IMU", ms, 0.1, -0.2, 0.3, 0.0, 0.0, -9.81, 0, 0)
    return w.save(path)


def modern_log(path: Path, ekf_type: float | None = None) -> Path:
    """Today's layouts: ATT in float degrees, XKF1 and NKF1 with their core, TimeUS."""
    w = DataFlashWriter()
    w.define(129, "PARM", "QNf", "TimeUS,Name,Value")
    w.define(163, "ATT", "QffffffB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,AEKF")
    w.define(200, "NKF1", "QBccCfffffffccce",
             "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH")
    w.define(212, "XKF1", "QBccCfffffffccce",
             "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH")
    if ekf_type is not None:
        w.write("PARM", 1000, b"AHRS_EKF_TYPE", ekf_type)
    for k, t in enumerate(ATT_TIMES):
        us = int(round(t * 1e6))
        w.write("ATT", us, 0.0, roll_deg(t), 0.0, pitch_deg(t), 0.0, yaw_deg(t), 3)
        if k % 5 == 0:
            n, e, d = ned(t)
            for name, offset in (("XKF1", 0.0), ("NKF1", 100.0)):  # EKF2 100 m north
                for core, lie in ((0, 0.0), (1, 50.0)):  # core 1 50 m east
                    w.write(name, us, core, 0, 0, 0, 0.5, 0.0, -0.1, 0.0, n + offset, e + lie,
                            d, 0, 0, 0, 0)
    return w.save(path)


def dfreader_messages(path: Path) -> list:
    reader = DFReader.DFReader_binary(str(path), zero_time_base=True)
    out = []
    while (m := reader.recv_msg()) is not None:
        out.append(m)
    return out


def test_dfreader_reads_the_timems_era_log_as_written(tmp_path):
    msgs = dfreader_messages(timems_log(tmp_path / "copter32.bin"))
    att = [m for m in msgs if m.get_type() == "ATT"]
    assert len(att) == len(ATT_TIMES)
    assert att[1].TimeMS == 10020
    assert att[1].Roll == pytest.approx(roll_deg(10.02), abs=0.006)  # 'c': centidegrees / 100
    gps = [m for m in msgs if m.get_type() == "GPS"]
    assert gps[2].T == 10000 and gps[2].TimeMS == WEEK_MS0 + 10000 and gps[2].Status == 3
    assert gps[2].Lat == pytest.approx(ORIGIN[0], abs=1e-7)
    assert sum(m.get_type() == "EKF1" for m in msgs) == len(EKF_TIMES)


def state_at(data, t: float) -> int:
    i = int(np.argmin(np.abs(data.states.t - t)))
    assert data.states.t[i] == pytest.approx(t, abs=1e-9)
    return i


def test_timems_era_att_centidegrees_and_ekf1_position_come_out_in_si(tmp_path):
    data = read_log(timems_log(tmp_path / "copter32.bin"))
    assert data.kind == "dataflash"
    assert data.sources == {"attitude": "ATT", "position": "EKF1", "rates": "IMU"}
    assert not data.damage.damaged, data.damage.describe()
    s = data.states
    assert len(s) == len(ATT_TIMES)  # every ATT inside the EKF1 span, in seconds from TimeMS
    assert s.t[0] == pytest.approx(10.0) and s.t[-1] == pytest.approx(29.98)
    for t in (10.5, 17.3, 29.9):
        i = state_at(data, t)
        assert s.attitude[i, 0] == pytest.approx(math.radians(roll_deg(t)), abs=1e-4)
        assert s.attitude[i, 1] == pytest.approx(math.radians(pitch_deg(t)), abs=1e-4)
        assert np.allclose(s.position[i], ned(t), atol=1e-4)
        assert np.allclose(s.velocity[i], (0.5, 0.0, -0.1), atol=1e-6)
        assert np.allclose(s.rates[i], (0.1, -0.2, 0.3), atol=1e-6)
    i = state_at(data, 20.0)  # yaw 290 deg, stored as uint16 centidegrees 29000
    assert s.attitude[i, 2] == pytest.approx(math.radians(290.0 - 360.0), abs=1e-4)


def test_plain_integer_angles_are_centidegrees(tmp_path):
    data = read_log(timems_log(tmp_path / "raw.bin", att_format="IhhhhHH"))
    i = state_at(data, 17.3)
    assert data.states.attitude[i, 0] == pytest.approx(math.radians(roll_deg(17.3)), abs=1e-4)
    assert data.states.attitude[i, 2] == pytest.approx(
        math.radians(yaw_deg(17.3) - 360.0), abs=1e-4)


def test_gps_position_in_boot_time_about_the_first_fix(tmp_path):
    data = read_log(timems_log(tmp_path / "gps.bin", ("ATT", "GPS")))
    assert data.sources == {"attitude": "ATT", "position": "GPS"}
    s = data.states
    assert s.t[0] == pytest.approx(10.0) and s.t[-1] <= 30.0  # T, not the week's TimeMS
    for t in (12.0, 25.0):
        i = state_at(data, t)
        lat, lon, alt = geodetic(t)
        want = geodetic_to_local_ned(lat, lon, alt, ORIGIN)
        assert np.allclose(s.position[i], want, atol=0.02)  # 1e-7 deg and cm rounding
        assert np.allclose(s.position[i], np.subtract(ned(t), ned(10.0)), atol=0.02)
    assert np.allclose(s.velocity[len(s) // 2], (0.5, 0.0, -0.1), atol=0.05)
    assert s.attitude[state_at(data, 12.0), 0] == pytest.approx(math.radians(roll_deg(12.0)),
                                                                abs=1e-4)


def test_ahr2_stands_in_for_a_missing_att(tmp_path):
    data = read_log(timems_log(tmp_path / "ahr2.bin", ("AHR2", "EKF1")))
    assert data.sources["attitude"] == "AHR2"
    i = state_at(data, 17.3)
    assert data.states.attitude[i, 0] == pytest.approx(math.radians(roll_deg(17.3) + 1.0),
                                                       abs=1e-4)


def test_unreadable_att_fields_are_counted_and_ahr2_used(tmp_path):
    # damaged FMTs: ATT's Roll gets a string format (same length) and Yaw none (ValueError,
    # IndexError before), IMU's GyrY column another name (AttributeError before)
    path = timems_log(tmp_path / "badfmt.bin")
    blob = path.read_bytes()
    assert blob.count(b"IccccCC\0") == 1 and blob.count(b"GyrX,GyrY") == 1
    path.write_bytes(blob.replace(b"IccccCC\0", b"IcnnC\0\0\0")
                     .replace(b"GyrX,GyrY", b"GyrX,GyrQ"))
    data = read_log(path)
    assert data.sources == {"attitude": "AHR2", "position": "EKF1"}
    assert any(f"ATT {len(ATT_TIMES)}" in note and f"IMU {len(ATT_TIMES)}" in note
               for note in data.damage.notes)
    assert len(data.states) == len(ATT_TIMES)


def test_modern_log_float_degrees_core_0_and_the_ekf_ahrs_names(tmp_path):
    data = read_log(modern_log(tmp_path / "modern.bin"))
    assert data.sources["position"] == "XKF1"  # the newest EKF when no AHRS_EKF_TYPE
    i = state_at(data, 17.3)
    assert data.states.attitude[i, 0] == pytest.approx(math.radians(roll_deg(17.3)), abs=1e-5)
    assert np.allclose(data.states.position[i], ned(17.3), atol=1e-4)  # core 0 only
    ekf2 = read_log(modern_log(tmp_path / "ekf2.bin", ekf_type=2.0))
    assert ekf2.sources["position"] == "NKF1"
    assert ekf2.states.position[state_at(ekf2, 17.3), 0] == pytest.approx(
        ned(17.3)[0] + 100.0, abs=1e-4)


@pytest.mark.parametrize("parts,missing", [
    (("GPS", "IMU"), "lacks attitude: the log has none of ATT, AHR2"),
    (("ATT", "IMU"), "lacks position: the log has none of XKF1, NKF1, EKF1, POS, GPS"),
])
def test_a_log_without_a_piece_names_it_and_exits_2(tmp_path, parts, missing):
    path = timems_log(tmp_path / "partial.bin", parts)
    with pytest.raises(LogError, match=missing):
        read_log(path)
    for command in ("replay", "report"):
        code, _, err = run_cli(command, path, as_json=True)
        assert code == 2 and missing in err and err.count("\n") == 1


def test_replay_and_report_run_on_the_timems_era_log(tmp_path):
    path = timems_log(tmp_path / "copter32.bin")
    for command in ("replay", "report"):
        code, out, err = run_cli(command, path, as_json=True)
        assert code == 0, err
        r = json.loads(out)
        assert r["log"]["format"] == "dataflash" and r["log"]["states"] == len(ATT_TIMES)
        assert r["log"]["sources"]["position"] == "EKF1"
        assert r["reference"] == "hold" and r["tracking"]["samples"] > 0
        assert r["log"]["duration_s"] == pytest.approx(19.98)
        code, out, err = run_cli(command, path, as_json=False)
        assert code == 0 and "states from: attitude ATT, position EKF1, rates IMU" in out


def test_a_lone_impossible_time_drops_only_itself():
    t = np.array([0.0, 1e18, 0.02, 0.04, 0.04, np.nan, 0.06, 0.08])
    assert increasing(t).tolist() == [True, False, True, True, False, False, True, True]
    reset = np.array([5.0, 6.0, 0.0, 1.0, 2.0, 3.0])  # a reset: the longer part is kept
    assert increasing(reset).tolist() == [False, False, True, True, True, True]


@pytest.mark.process
def test_the_command_line_replays_and_reports_an_arducopter_32_log(tmp_path):
    path = timems_log(tmp_path / "copter32.bin")
    r = dualduct("replay", str(path), "--json", timeout=120)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert json.loads(r.stdout)["steps"] == len(ATT_TIMES)
    r = dualduct("report", str(path), "--out", str(tmp_path / "report"), timeout=180)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert json.loads((tmp_path / "report" / "report.json").read_text())["log"]["states"] \
        == len(ATT_TIMES)


def test_a_definition_dfreader_refuses_loses_only_its_own_messages(tmp_path):
    path = timems_log(tmp_path / "copter32.bin")
    intact = read_log(path)
    blob = path.read_bytes()
    assert blob.count(b"IffffffII\0") == 1
    path.write_bytes(blob.replace(b"IffffffII\0", b"IffXfffII\0"))  # IMU: no such character
    with pytest.raises(Exception, match="Unsupported format char"):
        DFReader.DFReader_binary(str(path))
    data = read_log(path)
    assert "rates" not in data.sources and data.counts.get("IMU", 0) == 0
    assert any("FMT definitions DFReader refuses (IMU)" in n for n in data.damage.notes)
    assert np.array_equal(data.states.t, intact.states.t)
    assert np.array_equal(data.states.attitude, intact.states.attitude)
    assert np.array_equal(data.states.position, intact.states.position)


def test_damaged_gyro_samples_drop_no_attitude_state(tmp_path):
    path = timems_log(tmp_path / "copter32.bin")
    intact = read_log(path)
    blob = bytearray(path.read_bytes())
    imu = [i for i in range(len(blob) - 2) if blob[i:i + 3] == HEAD + bytes([131])]
    for i in imu[100:110]:  # GyrY of ten IMU samples: NaN
        struct.pack_into("<f", blob, i + 3 + 4 + 4, math.nan)
    path.write_bytes(bytes(blob))
    data = read_log(path)
    assert np.array_equal(data.states.t, intact.states.t)
    assert np.isfinite(data.states.rates).all()


def test_a_burst_of_messages_of_a_wrong_length_loses_only_that_type(tmp_path):
    # a flipped FMT Length: none of ATT's 3000 messages in a row unpacks, and DFReader retries
    # each failure recursively (RecursionError, the whole log refused, before)
    w = DataFlashWriter()
    w.define(163, "ATT", "QffffffB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,AEKF")
    w.define(141, "AHR2", "QccCfLLffff", "TimeUS,Roll,Pitch,Yaw,Alt,Lat,Lng,Q1,Q2,Q3,Q4")
    w.define(212, "XKF1", "QBccCfffffffccce",
             "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH")
    for k in range(3000):
        w.write("ATT", 5_000_000 + 1000 * k, 0.0, 1.0, 0.0, 2.0, 0.0, 3.0, 3)
    for t in ATT_TIMES:
        us = int(round(t * 1e6))
        w.write("AHR2", us, int(round(roll_deg(t) * 100)), 0, 0, 0.0, 0, 0, 1.0, 0.0, 0.0, 0.0)
        w.write("XKF1", us, 0, 0, 0, 0, 0.5, 0.0, -0.1, 0.0, *ned(t), 0, 0, 0, 0)
    blob = bytearray(w.data)
    at = blob.find(b"ATT\0QffffffB") - 1  # the definition's Length byte
    assert blob[at] == 36
    blob[at] = 35
    path = tmp_path / "burst.bin"
    path.write_bytes(bytes(blob))
    data = read_log(path)
    assert data.sources == {"attitude": "AHR2", "position": "XKF1"}
    assert any("FMT definitions DFReader refuses (ATT)" in n for n in data.damage.notes)
    assert len(data.states) == len(ATT_TIMES)
    i = state_at(data, 17.3)
    assert data.states.attitude[i, 0] == pytest.approx(math.radians(roll_deg(17.3)), abs=1e-4)
