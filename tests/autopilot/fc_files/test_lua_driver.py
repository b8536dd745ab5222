"""ArduPilot's Lua path: the shipped dualduct.lua run by the SITL's Lua host.

The script is the packaged file, byte for byte the one ``dualduct firmware ardupilot-lua``
installs; it runs with the parameters that command prints, on a model of ArduPilot's servo
outputs (:mod:`sitl.flight_controller.srv_channels`), fed with frames from pymavlink's own encoder.
Time is the flight controller's millis, advanced by the tests: a 400 Hz main loop (2.5 ms)
counts the overrides down, the script runs when it is due.
"""

from __future__ import annotations

import dataclasses
import math
import re
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from processes import dualduct

from autopilot.cli import main as cli_main
from autopilot.fc_files.ardupilot_lua import SCRIPT, TIMEOUT_MS, lua_parameters
from autopilot.vehicle.actuators import controls_to_pwm
from autopilot.vehicle.airframe import Airframe, load_airframe
from autopilot.wire.endpoint import mavlink
from autopilot.wire.output_profiles import output_profile
from sitl.flight_controller.scripting import ScriptHost
from sitl.flight_controller.srv_channels import ServoChannel, SrvChannels

DEFAULT = load_airframe("default")
# channels 9-14, every other output reversed, an off-centre trim: the mapping's corners
HIGH_REVERSED = dataclasses.replace(DEFAULT, outputs=tuple(
    dataclasses.replace(ch, channel=ch.channel + 8, reversed=i % 2 == 1,
                        pwm_trim=ch.pwm_trim if i < 2 else 1400)
    for i, ch in enumerate(DEFAULT.outputs)))
AIRFRAMES = {"default": DEFAULT, "high-reversed": HIGH_REVERSED}
LOOP_US = 2500  # ArduCopter's 400 Hz main loop
COMPANION = (1, mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
VALID = (0.25, 0.75, -0.5, 0.125, 1.0, -1.0)

controls = st.tuples(st.floats(0, 1, width=32), st.floats(0, 1, width=32),
                     *[st.floats(-1, 1, width=32)] * 4)


def command_frame(c: tuple[float, ...], *, sender: tuple[int, int] = COMPANION,
                  target: tuple[int, int] = (1, 1), group: int = 0, v1: bool = False) -> bytes:
    """SET_ACTUATOR_CONTROL_TARGET as pymavlink packs it."""
    mav = mavlink.MAVLink(None, srcSystem=sender[0], srcComponent=sender[1])
    msg = mav.set_actuator_control_target_encode(123, group, *target, [*c, 0.0, 0.0])
    return bytes(msg.pack(mav, force_mavlink1=v1))


class Rig:
    """The script on a simulated ArduCopter: its parameters, servo outputs, clock, links."""

    def __init__(self, airframe: Airframe = DEFAULT, source: str | Path = SCRIPT,
                 **host: Any) -> None:
        self.airframe = airframe
        self.params = {p.name: float(p.value) for p in lua_parameters(airframe)}
        self.params["SYSID_THISMAV"] = 1.0
        self.srv = SrvChannels.from_parameters(self.params.get, LOOP_US)
        self.t_us = 0
        self.armed = False
        self.texts: list[tuple[int, str]] = []
        self.sent: list[tuple[int, bytes]] = []
        self.mav = mavlink.MAVLink(None, srcSystem=COMPANION[0], srcComponent=COMPANION[1])
        self.host = ScriptHost(source, millis=lambda: self.t_us // 1000,
                               armed=lambda: self.armed, srv=self.srv,
                               get_param=self.params.get,
                               send_text=lambda s, t: self.texts.append((s, t)),
                               send_mavlink=lambda c, b: self.sent.append((c, b)), **host)
        self.advance(10)

    def advance(self, ms: float) -> None:
        """Run the flight controller for ``ms``: script when due, servo outputs every loop."""
        end = self.t_us + int(ms * 1000)
        while self.t_us < end:
            self.t_us += 500
            self.host.run_due(self.t_us // 1000)
            if self.t_us % LOOP_US == 0:
                self.srv.calc_pwm()

    def frame(self, c: tuple[float, ...], **kw: Any) -> bytes:
        return command_frame(c, **kw)

    def command(self, c: tuple[float, ...], ms: float = 4.0, **kw: Any) -> None:
        """One command, then ``ms`` of time."""
        self.host.deliver(self.frame(c, **kw), 0)
        self.advance(ms)

    def pwm(self) -> list[int]:
        return [self.srv.output_pwm(ch.channel - 1) for ch in self.airframe.outputs]

    def expected(self, c: tuple[float, ...]) -> list[int]:
        pwm = controls_to_pwm(c, self.airframe)
        return [pwm[ch.channel] for ch in self.airframe.outputs]

    def safe(self) -> list[int]:
        return self.expected((0.0, 0.0, 0.0, 0.0, 0.0, 0.0))

    def counter(self) -> int | None:
        """The last NAMED_VALUE_INT DD_REJECT the script sent."""
        parser = mavlink.MAVLink(None)
        values = [m.value for _, raw in self.sent
                  for m in [parser.decode(bytearray(raw))]
                  if m.get_type() == "NAMED_VALUE_INT" and m.name == "DD_REJECT"]
        return values[-1] if values else None


@pytest.fixture
def rig() -> Rig:
    r = Rig()
    r.armed = True
    return r


def test_the_host_runs_the_file_the_command_installs(tmp_path):
    assert cli_main(["firmware", "ardupilot-lua", "--out", str(tmp_path)]) == 0
    installed = (tmp_path / "scripts" / "dualduct.lua").read_bytes()
    r = Rig()
    assert r.host.script_bytes == installed == SCRIPT.read_bytes()
    assert r.host.running and r.host.error is None
    assert r.host.registered_ids == frozenset({mavlink.MAVLINK_MSG_ID_SET_ACTUATOR_CONTROL_TARGET})
    assert r.host.motors_initialised  # FRAME_CLASS 15: MotorsMatrix:init(0) lets Copter arm
    assert (6, "DD: ready, companion 1/191, timeout 20 ms") in r.texts
    # disarmed at boot: thrust at minimum, tilts at trim, under the script's overrides
    assert r.pwm() == r.safe()
    assert all(r.srv.overridden(ch.channel - 1) for ch in r.airframe.outputs)


@pytest.mark.parametrize("name", AIRFRAMES)
@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(c=controls, v1=st.booleans())
# thrust PWM exactly halfway (1062.5, 1187.5 us): Python's round() goes to the even one
@example(c=(0.0625, 0.1875, 0.0625, -0.0625, 0.1875, -0.1875), v1=False)
def test_commands_drive_the_outputs_by_the_airframe_mapping(name, c, v1):
    r = Rig(AIRFRAMES[name])
    r.armed = True
    r.command(c, v1=v1)
    got, want = r.pwm(), r.expected(c)
    for ch, g, w in zip(r.airframe.outputs, got, want, strict=True):
        assert g == w, f"{ch.function}: {g} us, the mapping gives {w} us for {c}"


def test_the_profile_encodes_what_the_script_accepts(rig):
    profile = output_profile("ardupilot-lua", DEFAULT)
    assert not profile.uses_offboard_mode
    msg = profile.encode(rig.mav, VALID, 5_000_000)
    rig.host.deliver(bytes(msg.pack(rig.mav)), 0)
    rig.advance(4)
    assert rig.pwm() == rig.expected(VALID)


BAD = {
    "nan": dict(c=(0.5, math.nan, 0, 0, 0, 0)),
    "inf": dict(c=(0.5, 0.5, math.inf, 0, 0, 0)),
    "thrust below 0": dict(c=(-0.01, 0.5, 0, 0, 0, 0)),
    "thrust above 1": dict(c=(0.5, 1.01, 0, 0, 0, 0)),
    "tilt beyond 1": dict(c=(0.5, 0.5, 0, 0, -1.5, 0)),
    "foreign system": dict(c=VALID, sender=(7, 191)),
    "foreign component": dict(c=VALID, sender=(1, 190)),
    "other vehicle": dict(c=VALID, target=(2, 1)),
    "other component": dict(c=VALID, target=(1, 191)),
    "group 1": dict(c=VALID, group=1),
}


def corrupted(frame: bytes) -> bytes:
    """The frame with a payload byte flipped and its CRC kept (a line error)."""
    b = bytearray(frame)
    b[14] ^= 0x40
    return bytes(b)


def test_bad_commands_change_no_output_and_are_counted(rig):
    rig.command((0.3, 0.3, 0.3, 0.3, 0.3, 0.3))  # first a report of zero goes out
    rig.advance(100)
    assert rig.counter() == 0
    flood = [rig.frame(**kw) for kw in BAD.values()]
    flood.append(corrupted(rig.frame((0.9, 0.9, 0.9, 0.9, 0.9, 0.9))))
    rig.command(VALID)
    want = rig.expected(VALID)
    for i, frame in enumerate(flood * 3):
        rig.host.deliver(frame, 0)
        if i % 4 == 3:
            rig.command(VALID, ms=2)  # the companion keeps commanding through the flood
        rig.advance(1)
        assert rig.pwm() == want, f"after {i + 1} bad frames"
    rig.command(VALID, ms=150)
    assert rig.host.running
    # the frames for another vehicle never reach the script (MAVLink_routing): not counted
    routed_away = 2 * 3
    assert rig.counter() == len(flood) * 3 - routed_away
    reasons = " ".join(t for _, t in rig.texts if t.startswith("DD: rejected"))
    assert "nan" in reasons


def test_a_full_queue_drops_the_newest_and_the_script_survives(rig):
    for _ in range(40):
        rig.host.deliver(rig.frame(BAD["nan"]["c"]), 0)
    rig.command(VALID, ms=0)  # the queue is full: this one is dropped too
    rig.advance(4)
    assert rig.pwm() == rig.safe()
    rig.command(VALID)
    assert rig.host.running
    assert rig.pwm() == rig.expected(VALID)
    rig.advance(200)
    assert rig.counter() == 5  # the queue of mavlink:init(5, 1) held five


def test_disarm_puts_the_outputs_at_their_safe_values(rig):
    rig.command(VALID)
    assert rig.pwm() == rig.expected(VALID)
    rig.armed = False
    for _ in range(5):
        rig.command(VALID)  # commands go on: they no longer drive anything
        assert rig.pwm() == rig.safe()
    assert (6, "DD: disarmed, outputs safe") in rig.texts


def test_command_timeout_puts_the_outputs_at_their_safe_values(rig):
    rig.command(VALID)
    rig.command(VALID, ms=0)  # the last one
    sent_ms = rig.t_us / 1000
    safe_at = None
    while safe_at is None:
        rig.advance(0.5)
        if rig.pwm() == rig.safe():
            safe_at = rig.t_us / 1000
        else:
            assert rig.pwm() == rig.expected(VALID)
    # within the timeout, one script period and one main loop after the last command
    assert TIMEOUT_MS < safe_at - sent_ms <= TIMEOUT_MS + 2 + LOOP_US / 1000
    assert (2, "DD: command timeout, outputs safe") in rig.texts
    rig.command(VALID)  # a fresh command takes over again
    assert rig.pwm() == rig.expected(VALID)


@pytest.mark.parametrize("release", [True, False], ids=["master", "older firmware"])
def test_a_dead_script_leaves_overrides_that_expire_to_the_safe_values(release):
    rig = Rig()
    rig.armed = True
    rig.srv.release_after_override = release
    rig.command(VALID)
    rig.host.running = False  # the script no longer runs (as after an error)
    limit = math.ceil(TIMEOUT_MS * 1000 / LOOP_US) + 1  # set_output_pwm_chan_timeout's loops
    loops = 0
    while rig.pwm() != rig.safe() and loops <= limit + 10:
        assert rig.pwm() == rig.expected(VALID)
        rig.srv.calc_pwm()
        loops += 1
    assert rig.pwm() == rig.safe()
    assert loops <= limit  # ceil(20 ms / 2.5 ms) loops, counted from the last refresh


def test_the_servo_outputs_come_from_the_printed_parameters():
    params = {p.name: float(p.value) for p in lua_parameters(HIGH_REVERSED)}
    srv = SrvChannels.from_parameters(params.get)
    for fn, ch in zip(range(94, 100), HIGH_REVERSED.outputs, strict=True):
        assert srv.find_channel(fn) == ch.channel - 1
    assert srv.find_channel(33) is None  # no Motor1 anywhere


def test_older_firmware_would_hold_the_last_pwm_without_set_output_scaled():
    srv = SrvChannels({0: ServoChannel(94, 1000, 2000, 1000)}, LOOP_US)
    srv.set_output_pwm_chan_timeout(0, 1700, 20)  # the have_pwm_mask bit is still set at boot
    for _ in range(20):
        srv.calc_pwm()
    assert srv.output_pwm(0) == 1700  # SRV_Channel::calc_pwm keeps a raw PWM
    srv.set_output_scaled(94, 0)
    srv.set_range(94, 1000)
    srv.calc_pwm()
    assert srv.output_pwm(0) == 1000


LUA_FAILURES = {
    "error in a run": ("local n = 0\nlocal function update()\n  n = n + 1\n"
                       "  if n == 2 then error('boom') end\n  return update, 1\nend\n"
                       "return update, 1\n", "Lua: scripts/script.lua:4: boom"),
    "syntax": ("return update(", "Lua: Error: scripts/script.lua:1: unexpected symbol"),
    "bad result count": ("return 1, 2, 3", "Lua: scripts/script.lua returned bad result count"),
    "no delay": ("local function f() return f, 'x' end return f, 1",
                 "Lua: scripts/script.lua did not return a delay (0x4)"),
    "CPU time": ("local function f() while true do end end return f, 1",
                 "Lua: scripts/script.lua exceeded time limit"),
    "pcall cannot hold on to the CPU": (
        "local function f() while true do pcall(function() while true do end end) end end "
        "return f, 1", "Lua: scripts/script.lua exceeded time limit"),
    "memory": ("local function f() local t = {} for i = 1, 1e7 do t[i] = i end end "
               "return f, 1", "Lua: not enough memory"),
    "binding argument": ("SRV_Channels:set_output_pwm_chan_timeout(40, 1500, 20)",
                         "Lua: bad argument #2 to 'set_output_pwm_chan_timeout' (argument out of "
                         "range)"),
}


@pytest.mark.parametrize("name", LUA_FAILURES)
def test_a_script_error_stops_the_script_and_is_reported(name):
    source, text = LUA_FAILURES[name]
    # the memory case needs more instructions than SCR_VM_I_COUNT's default to fill the heap
    r = Rig(source=source, vm_steps=10_000_000 if name == "memory" else 10_000)
    r.advance(50)
    assert not r.host.running
    assert any(s == 2 and t.startswith(text) for s, t in r.texts), r.texts
    assert r.host.arming_failure == f"Scripting: {r.host.error}"


def test_a_heap_too_small_for_lua_runs_nothing_and_says_so():
    r = Rig(heap_bytes=4096)
    assert not r.host.running
    assert r.texts == [(2, "Lua: Couldn't allocate a lua state")]
    r.host.deliver(command_frame(VALID), 0)  # nothing registered: dropped
    r.advance(10)
    assert r.pwm() == [0] * 6  # no script ever set them: no pulses


def test_a_script_that_returns_nothing_ends_quietly():
    r = Rig(source="gcs:send_text(6, 'once')")
    assert not r.host.running and r.host.error is None and r.texts == [(6, "once")]


def test_a_misconfigured_vehicle_cannot_arm_with_the_script():
    params = {p.name: float(p.value) for p in lua_parameters(DEFAULT)}
    params["SYSID_THISMAV"] = 1.0
    srv = SrvChannels({0: ServoChannel(94, 1000, 2000, 1000),
                       1: ServoChannel(95, 1000, 2000, 1000)})  # no Script3 output
    texts: list[tuple[int, str]] = []
    host = ScriptHost(SCRIPT, millis=lambda: 0, armed=lambda: False, srv=srv,
                      get_param=params.get, send_text=lambda s, t: texts.append((s, t)),
                      send_mavlink=lambda c, b: None)
    host.run_due(0)
    assert not host.running
    assert host.arming_failure is not None
    assert "no SERVOn_FUNCTION = 96 (Script3, alpha1)" in host.arming_failure


def _valid_crc_frame(payload: bytes, sysid: int, compid: int, v1: bool) -> bytes:
    """A frame of id 139 around any payload, with the right CRC."""
    n = len(payload)
    if v1:
        head = struct.pack("<BBBBB", n, 0, sysid, compid, 139)
    else:
        head = struct.pack("<BBBBBB", n, 0, 0, 0, sysid, compid) + (139).to_bytes(3, "little")
    crc = mavlink.x25crc(head + payload)
    crc.accumulate(bytes([168]))
    return (b"\xfe" if v1 else b"\xfd") + head + payload + struct.pack("<H", crc.crc)


fuzz_frames = st.one_of(
    st.binary(max_size=120),  # noise
    st.binary(max_size=60).map(lambda b: b"\xfd" + b),  # noise after a magic byte
    st.builds(_valid_crc_frame, st.binary(min_size=0, max_size=60),
              st.sampled_from([1, 2, 255]), st.sampled_from([191, 1, 0]), st.booleans()),
    st.builds(lambda f, i, x: bytes(b ^ x if k == i else b for k, b in enumerate(f)),
              st.just(command_frame(VALID)), st.integers(0, 54),
              st.integers(1, 255)),  # a valid command with one byte hit
)


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(frames=st.lists(fuzz_frames, min_size=1, max_size=12))
def test_fuzzed_bytes_never_stop_the_script(rig, frames):
    rig.command(VALID, ms=1)
    for f in frames:
        rig.host.deliver(f, 0)
        rig.advance(0.5)
        out = rig.pwm()
        assert rig.host.running, rig.host.error
        assert all(isinstance(p, int) and 800 <= p <= 2200 for p in out), out
    assert rig.host.error is None


# Every method the script calls, as docs.lua (libraries/AP_Scripting/docs/docs.lua, ArduPilot
# master as stored) documents it; a new call must be checked there and added here.
DOCUMENTED = {"MotorsMatrix:init", "SRV_Channels:find_channel", "SRV_Channels:get_emergency_stop",
              "SRV_Channels:set_angle", "SRV_Channels:set_output_pwm_chan_timeout",
              "SRV_Channels:set_output_scaled", "SRV_Channels:set_range", "arming:is_armed",
              "gcs:send_text", "mavlink:init", "mavlink:receive_chan", "mavlink:register_rx_msgid",
              "mavlink:send_chan", "param:add_param", "param:add_table", "param:get",
              "uint32_t_ud:toint"}
UINT32_VALUES = {"stamp", "millis()"}  # uint32_t_ud values in the script: receive_chan, millis


def test_the_script_calls_only_documented_bindings():
    code = "\n".join(line.split("--")[0] for line in SCRIPT.read_text().splitlines())
    calls = set(re.findall(r"([A-Za-z_]+(?:\(\))?):([a-z_]+)\(", code))
    named = {f"uint32_t_ud:{m}" if obj in UINT32_VALUES else f"{obj}:{m}" for obj, m in calls}
    assert named == DOCUMENTED
    assert set(re.findall(r"\b(millis|micros)\(\)", code)) == {"millis"}


def test_the_parameter_list_follows_the_airframe():
    params = {p.name: p.value for p in lua_parameters(HIGH_REVERSED, 3, 191, 40)}
    for fn, ch in zip(range(94, 100), HIGH_REVERSED.outputs, strict=True):
        assert params[f"SERVO{ch.channel}_FUNCTION"] == fn
        assert params[f"SERVO{ch.channel}_REVERSED"] == int(ch.reversed)
        assert params[f"SERVO{ch.channel}_TRIM"] == ch.pwm_trim
    assert (params["DD_SYSID"], params["DD_COMPID"], params["DD_TIMEOUT_MS"]) == (3, 191, 40)
    assert params["FRAME_CLASS"] == 15 and params["SCR_ENABLE"] == 1


@pytest.mark.process
def test_the_firmware_command_installs_the_script(tmp_path):
    r = dualduct("firmware", "ardupilot-lua", "--out", str(tmp_path), "--airframe",
                 "thesis_table", "--system-id", "5")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "scripts" / "dualduct.lua").read_bytes() == SCRIPT.read_bytes()
    lines = [ln.split() for ln in (tmp_path / "dualduct.param").read_text().splitlines()
             if ln and not ln.startswith("#")]
    params = {name: float(value) for name, value in lines}
    airframe = load_airframe("thesis_table")
    assert [params[f"SERVO{ch.channel}_FUNCTION"] for ch in airframe.outputs] == list(
        np.arange(94.0, 100.0))
    assert params["DD_SYSID"] == 5
    assert "SERVO1_FUNCTION" in r.stdout and "DD_TIMEOUT_MS" in r.stdout
    bad = dualduct("firmware", "ardupilot-lua", "--out", str(tmp_path / "dualduct.param"))
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
