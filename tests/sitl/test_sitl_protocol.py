"""The SITL as a MAVLink flight controller, over real UDP, as a separate process.

Each test starts ``python -m sitl`` (the ``ideal`` personality unless a test names another
``--firmware``: these are the core's rules) on ephemeral loopback ports and talks to it with a
pymavlink client (:class:`autopilot.wire.endpoint.MavLink`). Timing is checked in simulation time
(``time_boot_ms``/``time_usec``); wall-clock waits are bounded condition waits only.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from processes import ROOT

from autopilot.vehicle.actuators import to_actuator_set
from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import MavLink, mavlink
from autopilot.wire.tlog_writer import TlogWriter

pytestmark = pytest.mark.process  # real sockets and separate processes

M = mavlink
HOVER = 6.5 * 9.8 / 2.0 / 60.0  # normalised trim thrust: m g / 2 of 60 N per duct
CUT = [0.0] * 6
TRIM = [HOVER, HOVER, 0.0, 0.0, 0.0, 0.0]
WAIT = 20.0  # s, bound of every wall-clock wait (generous for loaded CI machines)


class Sitl:
    """A SITL child process and the companion-side pymavlink link to it."""

    def __init__(self, tmp_path: Path, *args: str, log: TlogWriter | None = None) -> None:
        port = free_udp_port()
        self.link = MavLink(f"udpin:127.0.0.1:{port}", 1, 191, tlog=log)
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "sitl", "--companion", f"udpout:127.0.0.1:{port}",
             "--exit-with-parent",
             *(() if "--firmware" in args else ("--firmware", "ideal")), *args],
            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.received: list[Any] = []  # everything, for checks after the fact
        self._unseen: list[Any] = []  # not yet looked at by expect()
        self._newest: Any = None  # ATTITUDE with the latest time_boot_ms
        self.last_state_ms = -1
        self.heartbeat = self.expect("HEARTBEAT")

    # -- plain receiving -------------------------------------------------------------------
    def recv(self, timeout: float = 0.5) -> list[Any]:
        msgs = self.link.recv(timeout)
        self.received.extend(msgs)
        self._unseen.extend(msgs)
        for m in msgs:
            if m.get_type() == "ATTITUDE" and (
                    self._newest is None or m.time_boot_ms > self._newest.time_boot_ms):
                self._newest = m
        return msgs

    def expect(self, mtype: str, cond: Callable[[Any], bool] | None = None,
               timeout: float = WAIT) -> Any:
        """Next message (in arrival order) of ``mtype`` passing ``cond``; skips the others."""
        deadline = time.monotonic() + timeout
        while True:
            while self._unseen:
                m = self._unseen.pop(0)
                if m.get_type() == mtype and (cond is None or cond(m)):
                    return m
            if time.monotonic() >= deadline:
                raise AssertionError(f"no {mtype} within {timeout} s")
            self.recv(0.2)
            if self.proc.poll() is not None and not self._unseen:
                raise AssertionError(f"SITL exited: {self.proc.stderr.read()}")

    def command(self, command: int, *params: float) -> Any:
        """COMMAND_LONG and its ACK (real-time SITL, or before lockstep has started)."""
        p = (list(params) + [0.0] * 7)[:7]
        self.link.send(self.link.mav.command_long_encode(1, 1, command, 0, *p))
        return self.expect("COMMAND_ACK", lambda m: m.command == command)

    # -- lockstep companion ----------------------------------------------------------------
    def next_state(self) -> Any:
        """Wait for an ATTITUDE with a time_boot_ms not answered yet."""
        deadline = time.monotonic() + WAIT
        while self._newest is None or self._newest.time_boot_ms <= self.last_state_ms:
            if time.monotonic() >= deadline:
                raise AssertionError("no new state")
            if self.proc.poll() is not None:
                raise AssertionError(f"SITL exited: {self.proc.stderr.read()}")
            self.recv(0.2)
        self.last_state_ms = self._newest.time_boot_ms
        return self._newest

    def answer(self, controls: list[float], before: list[Any] = ()) -> Any:
        """Answer the next new state: ``before`` messages, then one actuator command."""
        state = self.next_state()
        for msg in before:
            self.link.send(msg)
        self.link.send(self.actuator_target(controls, state.time_boot_ms))
        return state

    def actuator_target(self, controls: list[float], ms: int = 0, target: int = 1) -> Any:
        return self.link.mav.set_actuator_control_target_encode(
            ms * 1000, 0, target, 1, list(controls) + [0.0, 0.0])

    def cmd_msg(self, command: int, *params: float) -> Any:
        p = (list(params) + [0.0] * 7)[:7]
        return self.link.mav.command_long_encode(1, 1, command, 0, *p)

    def run(self, ticks: int, controls: list[float] | Callable[[int], list[float]]) -> None:
        for _ in range(ticks):
            c = controls(self.last_state_ms) if callable(controls) else controls
            self.answer(c)

    def acks(self, command: int) -> list[Any]:
        return [m for m in self.received
                if m.get_type() == "COMMAND_ACK" and m.command == command]

    def texts(self) -> list[str]:
        return [m.text for m in self.received if m.get_type() == "STATUSTEXT"]

    def of_type(self, mtype: str) -> list[Any]:
        return [m for m in self.received if m.get_type() == mtype]

    def stop(self) -> tuple[int, str, str]:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        out, err = self.proc.communicate(timeout=WAIT)
        self.link.close()
        return self.proc.returncode, out, err

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()
        self.link.close()


@pytest.fixture
def sitl(tmp_path: Path) -> Iterator[Callable[..., Sitl]]:
    started: list[Sitl] = []

    def start(*args: str, log: TlogWriter | None = None) -> Sitl:
        s = Sitl(tmp_path, *args, log=log)
        started.append(s)
        return s

    yield start
    for s in started:
        s.kill()


def _lockstep(s: Sitl, interval_us: int = 4000) -> None:
    """Companion start-up: control-rate streams, as the autopilot will request them."""
    for mid in (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED):
        assert s.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, mid, interval_us).result == \
            M.MAV_RESULT_ACCEPTED


def _enter_offboard_and_arm(s: Sitl, controls: list[float], force: bool = False) -> None:
    s.run(3, controls)
    s.answer(controls, [s.cmd_msg(M.MAV_CMD_DO_SET_MODE, 1, 6)])
    s.answer(controls, [s.cmd_msg(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196 if force else 0)])
    s.run(2, controls)
    assert s.acks(M.MAV_CMD_DO_SET_MODE)[-1].result == M.MAV_RESULT_ACCEPTED
    assert s.acks(M.MAV_CMD_COMPONENT_ARM_DISARM)[-1].result == M.MAV_RESULT_ACCEPTED


def _mission(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# --- identity, streams, intervals ---------------------------------------------------------

def test_heartbeat_identity_and_px4_hold_mode(sitl: Callable[..., Sitl]) -> None:
    s = sitl("--realtime")
    hb = s.heartbeat
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.type == M.MAV_TYPE_VTOL_TILTROTOR and hb.autopilot == M.MAV_AUTOPILOT_GENERIC
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert (hb.custom_mode >> 16) & 0xFF == 4 and (hb.custom_mode >> 24) == 3  # AUTO.LOITER
    assert hb.system_status == M.MAV_STATE_STANDBY
    assert s.expect("SYS_STATUS") is not None


def test_requested_attitude_rate_within_10_percent(sitl: Callable[..., Sitl]) -> None:
    s = sitl("--realtime")
    ack = s.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 10000)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    first = s.expect("ATTITUDE").time_boot_ms
    window_ms = 2000
    last = s.expect("ATTITUDE", lambda m: m.time_boot_ms >= first + window_ms + 50)
    stamps = [m.time_boot_ms for m in s.of_type("ATTITUDE")
              if first + 50 <= m.time_boot_ms < first + 50 + window_ms]
    assert last is not None
    rate = len(stamps) / (window_ms / 1000.0)
    assert abs(rate - 100.0) <= 10.0, rate
    # -1 disables, 0 restores the 50 Hz default
    assert s.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1).result == 0
    s.received.clear()
    s.expect("SYS_STATUS")
    s.received.clear()
    s.expect("SYS_STATUS")  # a full second of sim time later
    assert not s.of_type("ATTITUDE")
    assert s.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0).result == 0
    a = s.expect("ATTITUDE")
    b = s.expect("ATTITUDE", lambda m: m.time_boot_ms > a.time_boot_ms)
    assert b.time_boot_ms - a.time_boot_ms == 20
    unknown = s.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000)
    assert unknown.result == M.MAV_RESULT_DENIED


def test_request_message_and_unsupported_command(sitl: Callable[..., Sitl]) -> None:
    s = sitl("--realtime")
    ack = s.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    ver = s.expect("AUTOPILOT_VERSION")
    assert ver.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    ack = s.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    assert s.command(M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_UNSUPPORTED


def test_lockstep_state_pairs_share_time_and_advance_one_period(sitl: Callable[..., Sitl]) -> None:
    s = sitl("--lockstep", "--lockstep-timeout", "30")
    _lockstep(s, 4000)
    stamps = [s.answer(CUT).time_boot_ms for _ in range(20)]
    s.next_state()
    assert stamps[1:] == [stamps[0] + 4 * i for i in range(1, 20)]
    att = {m.time_boot_ms for m in s.of_type("ATTITUDE")}
    lpn = {m.time_boot_ms for m in s.of_type("LOCAL_POSITION_NED")}
    assert set(stamps) <= att & lpn


# --- arming, modes ---------------------------------------------------------------------------

def test_arming_denied_with_reason_then_accepted(sitl: Callable[..., Sitl]) -> None:
    s = sitl("--lockstep", "--lockstep-timeout", "30")
    _lockstep(s)
    nan = [math.nan] * 6
    s.run(3, nan)
    s.answer(nan, [s.cmd_msg(M.MAV_CMD_DO_SET_MODE, 1, 6)])
    s.run(1, nan)
    assert s.acks(M.MAV_CMD_DO_SET_MODE)[-1].result == M.MAV_RESULT_DENIED
    assert any("Offboard denied" in t for t in s.texts())
    # a valid stream makes offboard available
    s.run(3, CUT)
    s.answer(CUT, [s.cmd_msg(M.MAV_CMD_DO_SET_MODE, 1, 6)])
    s.run(1, CUT)
    assert s.acks(M.MAV_CMD_DO_SET_MODE)[-1].result == M.MAV_RESULT_ACCEPTED
    # the stream goes bad for more than the 0.5 s loss timeout: arming is denied
    s.run(130, nan)
    s.answer(nan, [s.cmd_msg(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)])
    s.run(1, nan)
    assert s.acks(M.MAV_CMD_COMPONENT_ARM_DISARM)[-1].result == M.MAV_RESULT_DENIED
    assert "Arming denied: no offboard actuator stream" in s.texts()
    # valid commands again: accepted, and the heartbeat shows armed in OFFBOARD
    s.run(2, CUT)
    s.answer(CUT, [s.cmd_msg(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)])
    s.run(1, CUT)
    assert s.acks(M.MAV_CMD_COMPONENT_ARM_DISARM)[-1].result == M.MAV_RESULT_ACCEPTED
    s.run(260, CUT)  # past one heartbeat period of sim time
    hb = s.of_type("HEARTBEAT")[-1]
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == 6 << 16
    assert hb.system_status == M.MAV_STATE_ACTIVE
    assert "Armed" in s.texts()


def test_arming_denied_when_not_level(sitl: Callable[..., Sitl], tmp_path: Path) -> None:
    mission = _mission(tmp_path, "tilted.yaml", "initial:\n  attitude_deg: [30, 0, 0]\n")
    s = sitl("--realtime", "--mission", mission)
    ack = s.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == M.MAV_RESULT_DENIED
    assert any(t.startswith("Arming denied: vehicle not level") for t in s.texts()), s.texts()


def test_leaving_offboard_with_another_main_mode(sitl: Callable[..., Sitl]) -> None:
    s = sitl("--lockstep", "--lockstep-timeout", "30")
    _lockstep(s, 20000)
    _enter_offboard_and_arm(s, CUT)
    s.answer(CUT, [s.cmd_msg(M.MAV_CMD_DO_SET_MODE, 1, 3)])  # POSCTL
    s.run(60, CUT)
    assert s.acks(M.MAV_CMD_DO_SET_MODE)[-1].result == M.MAV_RESULT_ACCEPTED
    hb = s.of_type("HEARTBEAT")[-1]
    assert (hb.custom_mode >> 16) & 0xFF == 3


# --- actuator commands ---------------------------------------------------------------------

def test_hover_trim_stream_keeps_the_vehicle_airborne(sitl: Callable[..., Sitl],
                                                      tmp_path: Path) -> None:
    mission = _mission(tmp_path, "air.yaml", "initial:\n  position_m: [0, 0, -5]\n")
    results = {}
    for name, controls in (("trim", TRIM), ("cut", CUT)):
        s = sitl("--lockstep", "--lockstep-timeout", "30", "--mission", mission)
        _lockstep(s, 4000)
        _enter_offboard_and_arm(s, controls, force=True)  # in the air: forced arm
        s.run(750, controls)  # 3 s of sim time
        z = [m.z for m in s.of_type("LOCAL_POSITION_NED")]
        results[name] = z
        servo = s.of_type("SERVO_OUTPUT_RAW")[-1]
        s.kill()
        if name == "trim":
            assert servo.servo1_raw == servo.servo2_raw == round(1000 + 1000 * HOVER)
            assert servo.servo3_raw == servo.servo5_raw == 1500
    assert max(results["trim"]) < -2.5  # still well above the ground after 3 s
    assert results["cut"][-1] == pytest.approx(0.0, abs=1e-6)  # without thrust: on the ground


def _servo_controls(servo: Any) -> list[int]:
    return [servo.servo1_raw, servo.servo2_raw, servo.servo3_raw, servo.servo4_raw,
            servo.servo5_raw, servo.servo6_raw]


def test_every_actuator_profile_is_obeyed(sitl: Callable[..., Sitl]) -> None:
    s = sitl("--lockstep", "--lockstep-timeout", "30")
    _lockstep(s, 4000)
    assert s.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
                     4000).result == 0
    _enter_offboard_and_arm(s, CUT)
    mav = s.link.mav
    c = [0.25, 0.75, 0.5, -0.5, 0.2, -0.2]
    expect = [1250, 1750, 1750, 1250, 1600, 1400]

    def check(send: Callable[[int], None]) -> None:
        for _ in range(3):
            state = s.next_state()
            send(state.time_boot_ms)
        servo = s.expect("SERVO_OUTPUT_RAW", lambda m: m.time_usec // 1000 > s.last_state_ms)
        assert _servo_controls(servo) == expect
        for _ in range(3):  # back to cut between profiles
            st = s.next_state()
            s.link.send(s.actuator_target(CUT, st.time_boot_ms))

    check(lambda ms: s.link.send(s.actuator_target(c, ms)))
    check(lambda ms: s.link.send(mav.hil_actuator_controls_encode(
        ms * 1000, c + [0.0] * 10, 0, 0)))
    check(lambda ms: s.link.send(mav.command_long_encode(
        1, 1, M.MAV_CMD_DO_SET_ACTUATOR, 0, *to_actuator_set(c), 0)))
    check(lambda ms: s.link.send(mav.rc_channels_override_encode(  # RCIN9..14, sticks ignored
        1, 1, *([65535] * 8), *expect, *([0] * 4))))
    assert not s.acks(M.MAV_CMD_DO_SET_ACTUATOR)  # a setpoint stream, not acknowledged


def test_bad_commands_are_rejected_counted_and_never_reach_the_plant(
        sitl: Callable[..., Sitl]) -> None:
    s = sitl("--lockstep", "--lockstep-timeout", "30")
    _lockstep(s, 4000)
    assert s.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
                     4000).result == 0
    _enter_offboard_and_arm(s, TRIM)
    mav = s.link.mav
    bad = [
        [math.nan] * 6, [HOVER, math.inf, 0, 0, 0, 0], [HOVER, HOVER, -math.inf, 0, 0, 0],
        [1.5, HOVER, 0, 0, 0, 0], [-0.1, HOVER, 0, 0, 0, 0], [HOVER, HOVER, 0, 0, 2.0, 0],
    ]
    for controls in bad:
        s.answer(controls)
    for _ in range(4):  # wrong target system / component: not ours, no clock tick
        st = s.next_state()
        s.link.send(s.actuator_target([1.0] * 6, st.time_boot_ms, target=7))
        s.link.send(mav.set_actuator_control_target_encode(0, 0, 1, 99, [1.0] * 8))
        s.link.send(s.actuator_target(TRIM, st.time_boot_ms))
    s.answer([math.nan] * 6, [mav.hil_actuator_controls_encode(0, [math.nan] * 16, 0, 0),
                              mav.command_long_encode(1, 1, M.MAV_CMD_DO_SET_ACTUATOR, 0,
                                                      *[math.nan] * 6, 0),
                              mav.rc_channels_override_encode(1, 1, 1500, *[0] * 17)])
    s.run(260, TRIM)  # a second of sim time: the counters are published
    trim_pwm = [round(1000 + 1000 * HOVER)] * 2 + [1500] * 4
    servos = [m for m in s.of_type("SERVO_OUTPUT_RAW") if m.time_usec > 100_000]
    assert servos and all(_servo_controls(m) == trim_pwm for m in servos)
    status = [m for m in s.of_type("ACTUATOR_OUTPUT_STATUS") if m.time_usec > 100_000]
    assert status and all(all(math.isfinite(v) for v in m.actuator[:12]) for m in status)
    named = {m.name: m.value for m in s.of_type("NAMED_VALUE_INT")}
    assert named["rej_nan"] == 3 + 3  # 3 bad answers, then NaN answer, HIL, DO_SET_ACTUATOR
    assert named["rej_range"] == 3
    assert named["rej_target"] == 8
    assert named["rej_rc"] == 1
    assert any(t.startswith("Rejected 18 cmds") for t in s.texts())
    hb = s.of_type("HEARTBEAT")[-1]
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED  # still flying on the valid stream
    rc, out, _ = s.stop()
    assert rc == 0 and "rejected 18" in out


# --- failsafe ------------------------------------------------------------------------------

def test_offboard_loss_failsafe_disarms_after_0_5_s_sim_time(sitl: Callable[..., Sitl]) -> None:
    s = sitl("--lockstep", "--lockstep-timeout", "0.25")
    period_ms = 4
    _lockstep(s, period_ms * 1000)
    assert s.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
                     period_ms * 1000).result == 0
    _enter_offboard_and_arm(s, [0.3, 0.3, 0, 0, 0, 0])
    s.run(50, [0.3, 0.3, 0, 0, 0, 0])
    s.run(1, [0.31, 0.31, 0, 0, 0, 0])  # the last valid command: its own PWM
    # the companion goes silent: the SITL falls back to real-time pacing
    s.expect("STATUSTEXT", lambda m: m.text.startswith("Failsafe: offboard lost"))
    cut = s.expect("SERVO_OUTPUT_RAW", lambda m: m.servo1_raw == 1000)
    # the SITL took the last command between the last publication of the outputs before it
    # and the first after it (the state it answers only if lockstep held: a pause of this
    # test process beyond the 0.25 s lockstep timeout, as on a loaded machine, puts the SITL
    # in real time, where a command counts when it comes)
    servos = s.of_type("SERVO_OUTPUT_RAW")
    before = [m.time_usec for m in servos if m.servo1_raw == 1300][-1] / 1000.0  # ms
    after = [m.time_usec for m in servos if m.servo1_raw == 1310][0] / 1000.0  # ms
    cut_ms = cut.time_usec / 1000.0
    assert cut_ms - after >= 500.0 - period_ms and cut_ms - before <= 500.0 + period_ms, \
        (before, after, cut_ms)
    hb = s.expect("HEARTBEAT", lambda m: not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb.system_status == M.MAV_STATE_CRITICAL
    assert any("real-time pacing" in t for t in s.texts())
    rc, out, _ = s.stop()
    assert rc == 0 and "failsafes 1" in out


def test_failsafe_hold_trim_action_keeps_thrust(sitl: Callable[..., Sitl]) -> None:
    s = sitl("--lockstep", "--lockstep-timeout", "30", "--failsafe-action", "hold-trim")
    _lockstep(s, 4000)
    _enter_offboard_and_arm(s, [0.3, 0.3, 0, 0, 0, 0])
    s.run(175, [math.nan] * 6)  # invalid commands still tick the clock: 0.7 s
    assert any(t == "Failsafe: offboard lost, hold-trim" for t in s.texts())
    st = s.of_type("ACTUATOR_OUTPUT_STATUS")[-1]
    assert st.actuator[0] == pytest.approx(HOVER, rel=1e-6)
    s.run(3, TRIM)  # valid commands return: control resumes
    assert "Offboard control regained" in s.texts()


# --- determinism, logs, process behaviour --------------------------------------------------

NOISY = """\
sim:
  seed: 3
  sensors: {attitude_noise_deg: 0.5, position_noise_m: 0.01}
  disturbance: {torque_n_m: [0.2, 0.2, 0.2], force_n: [1, 1, 1]}
  wind: {turbulence: {sigma_m_s: [0.5, 0.5, 0.2]}}
"""


def _scripted_flight(sitl: Callable[..., Sitl], mission: str, log_dir: Path,
                     seed: str) -> Path:
    s = sitl("--lockstep", "--lockstep-timeout", "30", "--mission", mission, "--seed", seed,
             "--log", str(log_dir), "--duration", "2")
    _lockstep(s, 4000)

    def controls(ms: int) -> list[float]:
        climb = 0.62 if ms < 1000 else HOVER
        return [climb, climb, 0.1 * math.sin(ms / 300.0), 0.0, 0.05, -0.05]

    _enter_offboard_and_arm(s, controls(0))
    while s.proc.poll() is None:
        try:
            s.answer(controls(s.last_state_ms))
        except AssertionError:
            break
    rc, out, _ = s.stop()
    assert rc == 0, out
    return log_dir / "sitl.tlog"


Decoded = list[tuple[str, int, dict[str, Any]]]  # type, source component, fields


def _decoded(path: Path, whole: bool = False) -> Decoded:
    """Messages of a tlog; from the first actuator command on unless ``whole``."""
    from pymavlink import mavutil
    conn = mavutil.mavlink_connection(str(path))
    out = []
    while (m := conn.recv_msg()) is not None:
        out.append((m.get_type(), m.get_srcComponent(), m.to_dict()))
    conn.close()
    if whole:
        return out
    start = next(i for i, (t, _, _) in enumerate(out) if t == "SET_ACTUATOR_CONTROL_TARGET")
    return out[start:]


def _directions(msgs: Decoded) -> tuple[list[tuple[str, dict[str, Any]]], ...]:
    """The log's two directions, each in its order, less lockstep re-sends and the answers
    they draw: a state message or an actuator command equal to the last one of its type (the
    SITL re-publishes a state after 50 ms of wall time without an answer, and the client
    answers the copy again, so how many there are depends on the machine's load, not on the
    simulation).

    The directions are compared apart because the tlog stamps each packet where it crossed the
    link, as MAVProxy's do: datagrams the client sent back to back (a command, then its
    actuator answer) reach the SITL in one read or in two as the kernel delivers them, so the
    SITL's replies to the first land in the log before or after the second."""
    last: dict[str, dict[str, Any]] = {}
    sent: list[tuple[str, dict[str, Any]]] = []  # by the SITL (component 1)
    received: list[tuple[str, dict[str, Any]]] = []  # from the client
    for kind, component, fields in msgs:
        if kind in ("ATTITUDE", "LOCAL_POSITION_NED", "SET_ACTUATOR_CONTROL_TARGET") and \
                last.get(kind) == fields:
            continue
        last[kind] = fields
        (sent if component == 1 else received).append((kind, fields))
    return sent, received


def test_two_lockstep_runs_with_the_same_seed_give_identical_logs(
        sitl: Callable[..., Sitl], tmp_path: Path) -> None:
    mission = _mission(tmp_path, "noisy.yaml", NOISY)
    a = _directions(_decoded(_scripted_flight(sitl, mission, tmp_path / "a", "7")))
    b = _directions(_decoded(_scripted_flight(sitl, mission, tmp_path / "b", "7")))
    c = _directions(_decoded(_scripted_flight(sitl, mission, tmp_path / "c", "8")))
    sent, received = a
    assert len(sent) > 1000 and len(received) >= 490
    assert sum(1 for t, _ in sent if t == "ATTITUDE") >= 490
    assert a == b
    assert a[0] != c[0]  # the seed matters: the comparison can fail


def test_tlog_readable_by_mavutil_and_mavlogdump(sitl: Callable[..., Sitl],
                                                  tmp_path: Path) -> None:
    path = _scripted_flight(sitl, _mission(tmp_path, "n.yaml", NOISY), tmp_path / "log", "1")
    types = {t for t, _, _ in _decoded(path, whole=True)}
    assert {"ATTITUDE", "LOCAL_POSITION_NED", "SET_ACTUATOR_CONTROL_TARGET", "HEARTBEAT",
            "SERVO_OUTPUT_RAW", "COMMAND_ACK", "COMMAND_LONG"} <= types
    script = shutil.which("mavlogdump.py")
    cmd = [script] if script else [sys.executable, "-m", "pymavlink.tools.mavlogdump"]
    res = subprocess.run(cmd + ["--types", "ATTITUDE,SET_ACTUATOR_CONTROL_TARGET", str(path)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    lines = res.stdout.splitlines()
    assert sum("ATTITUDE {" in ln for ln in lines) >= 490
    assert sum("SET_ACTUATOR_CONTROL_TARGET {" in ln for ln in lines) >= 490


def test_sigterm_exits_cleanly_with_a_summary(sitl: Callable[..., Sitl]) -> None:
    s = sitl("--realtime")
    s.expect("ATTITUDE")
    rc, out, err = s.stop()
    assert rc == 0, err
    line = out.strip().splitlines()[-1]
    assert line.startswith("sitl (ideal): sim ") and "packets in" in line
    assert "rejected 0" in line


@pytest.mark.parametrize("args, needle", [
    (["--airframe", "no_such_frame"], "no such airframe"),
    (["--mission", "missing.yaml"], "cannot read file"),
    (["--mission", "BAD"], "sim.sensors.bogus"),
    (["--companion", "udpin:10.1.2.3:14540"], "not a loopback address"),
    (["--companion", "carrier-pigeon"], "cannot open"),
])
def test_bad_input_exits_2_with_one_line(tmp_path: Path, args: list[str], needle: str) -> None:
    if "BAD" in args:
        args = ["--mission", _mission(tmp_path, "bad.yaml", "sim:\n  sensors: {bogus: 1}\n")]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    res = subprocess.run([sys.executable, "-m", "sitl", *args, "--duration", "0.1"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr


# --- MAVProxy ------------------------------------------------------------------------------

def test_mavproxy_sees_the_vehicle_on_the_gcs_stream(sitl: Callable[..., Sitl],
                                                     tmp_path: Path) -> None:
    mavproxy = shutil.which("mavproxy.py")
    if mavproxy is None:
        pytest.skip("MAVProxy not installed (pip install mavproxy)")
    port = free_udp_port()
    logfile = tmp_path / "mavproxy.tlog"
    proxy = subprocess.Popen(
        [mavproxy, f"--master=udpin:127.0.0.1:{port}", "--non-interactive",
         f"--state-basedir={tmp_path}", f"--logfile={logfile}"],
        cwd=tmp_path, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(proxy.stdout.readline, "")),
                              daemon=True)
    reader.start()
    try:
        sitl("--realtime", "--gcs", f"udpout:127.0.0.1:{port}")

        def attitude_logged() -> bool:
            from pymavlink import mavutil
            if not logfile.exists():
                return False
            conn = mavutil.mavlink_connection(str(logfile))
            try:
                m = conn.recv_match(type="ATTITUDE")
                return m is not None and m.get_srcSystem() == 1
            finally:
                conn.close()

        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (
                any("online system 1" in ln for ln in lines) and attitude_logged()):
            time.sleep(0.2)
        text = "".join(lines)
        assert "Detected vehicle 1:1" in text, text
        assert "online system 1" in text, text
        assert attitude_logged(), text
    finally:
        proxy.terminate()
        try:
            proxy.wait(timeout=WAIT)
        except subprocess.TimeoutExpired:
            proxy.kill()
            proxy.wait()


def test_lockstep_ignores_duplicate_and_stale_answers_and_resends_a_lost_state(
        sitl: Callable[..., Sitl]) -> None:
    s = sitl("--lockstep", "--lockstep-timeout", "30")
    _lockstep(s, 4000)
    s.answer(CUT)
    first = s.answer(CUT).time_boot_ms  # > 0: a time_usec of 0 means "unstamped"
    for _ in range(20):  # every state answered twice, plus once more with an old stamp
        st = s.next_state()
        for _ in range(2):
            s.link.send(s.actuator_target(CUT, st.time_boot_ms))
        s.link.send(s.actuator_target(CUT, first))
    st = s.next_state()
    # one 4 ms period per state: the extra answers moved nothing
    assert st.time_boot_ms == first + 21 * 4
    # an answer that never comes: the same state is published again (same stamp), not a new one
    same = lambda m: m.time_boot_ms == st.time_boot_ms  # noqa: E731
    s.expect("ATTITUDE", same)  # the publication (next_state() looked at it, left it unseen)
    s.expect("ATTITUDE", same)  # its re-send
    assert all(m.time_boot_ms <= st.time_boot_ms for m in s.of_type("ATTITUDE"))
    s.link.send(s.actuator_target(CUT, st.time_boot_ms))
    assert s.next_state().time_boot_ms == st.time_boot_ms + 4


class _StalledClock:
    """``time`` for the SITL's main loop: the real clock plus the stalls a test injects."""

    def __init__(self) -> None:
        self.stalled_s = 0.0  # s wall, total of the injected stalls

    def monotonic(self) -> float:
        return time.monotonic() + self.stalled_s


@dataclass
class _InProcess:
    """A core SITL in this process after its t = 0 state, and a client link to it."""

    fc: Any  # sitl.flight_controller.core.FlightController
    client: MavLink
    link: MavLink  # the SITL's side
    period: int  # physics steps of one control period
    period_us: int  # us of one control period


@pytest.fixture
def in_process() -> Iterator[_InProcess]:
    from autopilot.vehicle.airframe import load_airframe
    from sitl.flight_controller.core import FlightController
    from sitl.plant import Plant
    from sitl.scenario import SimConfig

    airframe = load_airframe("default")
    port = free_udp_port()
    client = MavLink(f"udpin:127.0.0.1:{port}", 1, 191)
    link = MavLink(f"udpout:127.0.0.1:{port}", 1, 1)
    try:
        fc = FlightController(Plant(airframe, SimConfig(), seed=0), airframe, link)
        fc.run(duration=0.0)  # the t = 0 state: the client learns where the SITL is
        assert any(m.get_type() == "ATTITUDE" for m in client.recv(WAIT))
        period = fc.peers[0].control_period(fc.clock)
        yield _InProcess(fc, client, link, period,
                         period * 1_000_000 // round(fc.clock.rate_hz))
    finally:
        client.close()
        link.close()


def test_a_stall_of_the_sitl_itself_is_not_the_companions_silence(
        in_process: _InProcess, monkeypatch: pytest.MonkeyPatch) -> None:
    """The SITL is descheduled for longer than ``lockstep_timeout_s`` right after publishing a
    state, and the answer arrives meanwhile: on waking the answer ticks the clock; the stall is
    neither a re-send nor the real-time fallback (a loaded CI machine did this to flights)."""
    from sitl.flight_controller import core

    fc, client, period_us = in_process.fc, in_process.client, in_process.period_us
    stalled_at = 5 * period_us  # the state after which the SITL stalls

    def answer(usec: int) -> Any:
        return client.mav.set_actuator_control_target_encode(usec, 0, 1, 1, CUT + [0, 0])

    clock = _StalledClock()
    monkeypatch.setattr(core, "time", clock)
    published = fc.lockstep.published

    def publish_then_stall(state_usec: int, read: int, now: float) -> None:
        published(state_usec, read, now)
        if state_usec == stalled_at:  # the answer comes while the SITL does not run
            client.send(answer(state_usec))
            assert fc._select({in_process.link.fileno(): fc.peers[0]}, WAIT), \
                "the answer is lost"
            clock.stalled_s += 2.0 * fc.config.lockstep_timeout_s

    monkeypatch.setattr(fc.lockstep, "published", publish_then_stall)
    for k in range(5):  # the answers to the states before the stall, queued at once
        client.send(answer(k * period_us))
    fc.run(duration=6 * period_us / 1e6)
    assert fc.lockstep.ticks == 6 and fc.clock.time_usec == 6 * period_us
    assert not fc.lockstep.fallback and fc.lockstep.resends == 0
    texts = [m.text for m in client.recv(WAIT) if m.get_type() == "STATUSTEXT"]
    assert not any("real-time pacing" in t for t in texts), texts


def test_unstamped_commands_waiting_behind_the_answer_do_not_tick_the_states_it_draws(
        in_process: _InProcess, monkeypatch: pytest.MonkeyPatch) -> None:
    """The SITL reads an unstamped answer and, in the same read, more unstamped commands sent
    before the companion could see the next state (its telemetry-loss commands while the SITL
    was slow, or duplicates): only the answer ticks; the next read's command answers the next
    state. Ticking each would run the clock ahead of the companion, its commands periods late."""
    fc, client, period_us = in_process.fc, in_process.client, in_process.period_us

    def unstamped() -> Any:  # DO_SET_ACTUATOR: the px4-actuator-set profile's answer
        return client.mav.command_long_encode(1, 1, M.MAV_CMD_DO_SET_ACTUATOR, 0,
                                              *to_actuator_set(CUT), 0)

    for _ in range(4):  # the answer to the boot state, and three behind it: one read
        client.queue(unstamped())
    client.flush()  # (one datagram, so one read whatever the kernel's timing)
    assert fc._select({in_process.link.fileno(): fc.peers[0]}, WAIT), "the datagram is lost"
    published = fc.lockstep.published

    def publish_then_answer(state_usec: int, read: int, now: float) -> None:
        published(state_usec, read, now)
        if state_usec == period_us:  # the companion's answer to the state the tick drew
            client.send(unstamped())

    monkeypatch.setattr(fc.lockstep, "published", publish_then_answer)
    fc.run(duration=2 * period_us / 1e6)
    assert fc.lockstep.ticks == 2 and fc.lockstep.stale == 3
    assert not fc.lockstep.fallback


def test_a_stall_between_the_tick_and_the_state_it_draws_is_not_the_companions_silence(
        in_process: _InProcess, monkeypatch: pytest.MonkeyPatch) -> None:
    """The SITL is descheduled for longer than ``lockstep_timeout_s`` after a tick and before
    the state it draws goes out (seen in a Lua-driver flight under load: answer in, 1.6 s, the
    next state out, then the fallback): the companion's time to answer starts at the state."""
    from sitl.flight_controller import core

    fc, client, period_us = in_process.fc, in_process.client, in_process.period_us
    clock = _StalledClock()
    monkeypatch.setattr(core, "time", clock)
    publish = fc.publisher.publish

    def stall_then_publish(step: int, force: bool = False) -> bool:
        if step == 3 * in_process.period:  # after the tick of the state before, ahead of it
            clock.stalled_s += 2.0 * fc.config.lockstep_timeout_s
        return publish(step, force)

    monkeypatch.setattr(fc.publisher, "publish", stall_then_publish)
    for k in range(3):
        client.send(client.mav.set_actuator_control_target_encode(
            k * period_us, 0, 1, 1, CUT + [0, 0]))
    fc.run(duration=3 * period_us / 1e6)  # ends just after the stalled publication
    assert fc.lockstep.ticks == 3 and fc.clock.time_usec == 3 * period_us
    assert not fc.lockstep.fallback and fc.lockstep.resends == 0

