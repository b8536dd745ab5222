"""The px4-1.13 and px4-1.14 SITL personalities against PX4's rules (sitl/flight_controller/px4.py).

A personality around a real :class:`~sitl.plant.Plant` talks over real UDP loopback to a
client link in the test, message by message, in lockstep: every answer of the client ticks the
clock by one control period (ATTITUDE at PX4's ONBOARD 100 Hz: 10 ms), so "the companion
stops" is the client sending nothing but other messages while the test advances the clock.
Parameters are set the way a GCS sets them: PARAM_SET with PX4's bytewise integers.
"""

from __future__ import annotations

import math
import struct
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from processes import Inbox

from autopilot.vehicle.actuators import from_actuator_set
from autopilot.vehicle.airframe import load_airframe
from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import MavLink, mavlink
from autopilot.wire.output_profiles import Px4ActuatorSet
from autopilot.wire.protocol import PX4_MAIN_OFFBOARD, decode_flight_sw_version, px4_main_mode
from sitl.flight_controller.identity import COMPONENT_ID, SYSTEM_ID
from sitl.flight_controller.outputs import CUT
from sitl.flight_controller.px4 import Px4, Px4v113, Px4v114
from sitl.flight_controller.px4_commander import NO_RC_FAILSAFE
from sitl.plant import Plant
from sitl.scenario import SimConfig

pytestmark = pytest.mark.process

M = mavlink
WAIT = 5.0  # s, bound of every wall-clock wait for a datagram on loopback
AIRFRAME = load_airframe("default")
TRIM = (0.5, 0.5, 0.25, -0.25, 0.0, 0.0)  # normalised, exact in float32
PERIOD_S = 0.01  # s, one lockstep tick at PX4's default ATTITUDE rate (100 Hz)


def bytewise(value: int) -> float:
    """An int32 parameter value as PX4 carries it in PARAM_SET/PARAM_VALUE.param_value."""
    return float(struct.unpack("<f", struct.pack("<i", value))[0])


class Bench(Inbox):
    """A PX4 personality and the companion-side client link to it."""

    def __init__(self, cls: type[Px4]) -> None:
        port = free_udp_port()
        self.client = MavLink(f"udpin:127.0.0.1:{port}", 1, M.MAV_COMP_ID_ONBOARD_COMPUTER)
        self.link = MavLink(f"udpout:127.0.0.1:{port}", SYSTEM_ID, COMPONENT_ID)
        self.fc = cls(Plant(AIRFRAME, SimConfig(), seed=0), AIRFRAME, self.link)
        self.mav = self.client.mav
        self._unseen: list[Any] = []
        self.fc.run(duration=0.0)
        self.boot_heartbeat = self.expect("HEARTBEAT")

    def close(self) -> None:
        self.client.close()
        self.link.close()

    def deliver(self, *msgs: Any) -> None:
        """Send ``msgs`` from the client and let the controller handle them, in order."""
        for msg in msgs:
            self.client.send(msg)
        got: list[Any] = []
        deadline = time.monotonic() + WAIT
        while len(got) < len(msgs):
            assert time.monotonic() < deadline, "a message did not arrive"
            got += self.link.recv(WAIT)
        for m in got:
            self.fc.handle(m, self.fc.peers[0])

    def texts(self) -> list[str]:
        """Every STATUSTEXT received so far and not yet read, chunks joined."""
        self._unseen.extend(self.client.recv(0.05))
        out: list[str] = []
        for m in [m for m in self._unseen if m.get_type() == "STATUSTEXT"]:
            self._unseen.remove(m)
            if m.id and m.chunk_seq > 0 and out:
                out[-1] += m.text
            else:
                out.append(m.text)
        return out

    def command(self, command: int, *params: float) -> Any:
        p = (list(params) + [0.0] * 7)[:7]
        return self.mav.command_long_encode(SYSTEM_ID, COMPONENT_ID, command, 0, *p)

    def ack(self, command: int, *params: float) -> int:
        self.deliver(self.command(command, *params))
        return self.expect("COMMAND_ACK", lambda m: m.command == command).result

    def param_set(self, name: str, value: float, integer: bool = True) -> Any:
        """PARAM_SET as a GCS sends it (ints bytewise); the PARAM_VALUE answer."""
        wire, ptype = (bytewise(int(value)), M.MAV_PARAM_TYPE_INT32) if integer else \
            (float(value), M.MAV_PARAM_TYPE_REAL32)
        self.deliver(self.mav.param_set_encode(SYSTEM_ID, COMPONENT_ID, name.encode(), wire,
                                               ptype))
        return self.expect("PARAM_VALUE", lambda m: m.param_id == name)

    def keepalive(self) -> Any:
        """The px4-actuator-set profile's SET_POSITION_TARGET_LOCAL_NED keepalive."""
        return Px4ActuatorSet(AIRFRAME).keepalive(self.mav, 0)[0]

    def actuator_set(self, values: tuple[float, ...], index: float = 0.0) -> Any:
        """COMMAND_LONG DO_SET_ACTUATOR with PX4's -1..1 values."""
        return self.command(M.MAV_CMD_DO_SET_ACTUATOR, *values, index)

    def target(self, controls: tuple[float, ...]) -> Any:
        return self.mav.set_actuator_control_target_encode(
            0, 0, SYSTEM_ID, COMPONENT_ID, list(controls) + [0.0, 0.0])

    def offboard(self) -> int:
        return self.ack(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                        PX4_MAIN_OFFBOARD)

    def arm(self) -> int:
        return self.ack(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def run_for(self, seconds: float, answer: Callable[[], list[Any]]) -> None:
        """Tick the lockstep clock for ``seconds`` with the client's ``answer()`` messages
        (the last of which must tick: a DO_SET_ACTUATOR or SET_ACTUATOR_CONTROL_TARGET)."""
        for _ in range(round(seconds / PERIOD_S)):
            self.deliver(*answer())

    def silent_for(self, seconds: float) -> None:
        """The companion sends nothing while ``seconds`` of simulation time pass (what the
        SITL's real-time pacing does, without waiting for the wall clock)."""
        fc = self.fc
        fc._advance(fc.clock.step + fc.clock.steps(seconds))


@pytest.fixture
def v113() -> Iterator[Bench]:
    b = Bench(Px4v113)
    yield b
    b.close()


@pytest.fixture
def v114() -> Iterator[Bench]:
    b = Bench(Px4v114)
    yield b
    b.close()


def applied(bench: Bench) -> tuple[float, ...]:
    return tuple(round(v, 6) for v in bench.fc.outputs.applied)


# -- both versions ---------------------------------------------------------------------------

@pytest.mark.parametrize("cls", [Px4v113, Px4v114])
def test_heartbeat_is_px4s_and_parameters_use_px4_names(cls: type[Px4]) -> None:
    bench = Bench(cls)
    try:
        hb = bench.boot_heartbeat
        assert hb.autopilot == M.MAV_AUTOPILOT_PX4
        assert hb.custom_mode == (4 << 16) | (3 << 24)  # AUTO.LOITER
        bench.deliver(bench.mav.param_request_read_encode(SYSTEM_ID, COMPONENT_ID,
                                                          b"COM_OF_LOSS_T", -1))
        assert bench.expect("PARAM_VALUE").param_value == pytest.approx(0.5)  # sim.failsafe
        answer = bench.param_set("MAV_SYS_ID", 1)
        assert answer.param_type == M.MAV_PARAM_TYPE_INT32 and answer.param_value == bytewise(1)
        bench.deliver(bench.command(M.MAV_CMD_REQUEST_MESSAGE,
                                    M.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
        # PX4 sends the message, then the ACK (px4.py, Px4.__init__)
        version, ack = bench.arrivals(("AUTOPILOT_VERSION", "COMMAND_ACK"), 2)
        assert version.get_type() == "AUTOPILOT_VERSION" and ack.get_type() == "COMMAND_ACK"
        assert ack.command == M.MAV_CMD_REQUEST_MESSAGE and ack.result == M.MAV_RESULT_ACCEPTED
        assert version.capabilities & M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        assert str(decode_flight_sw_version(version.flight_sw_version)) == \
            {Px4v113: "1.13.3", Px4v114: "1.14.0"}[cls]
    finally:
        bench.close()


@pytest.mark.parametrize("cls", [Px4v113, Px4v114])
def test_the_onboard_instance_streams_attitude_at_100_hz_and_position_at_30_hz(
        cls: type[Px4]) -> None:
    bench = Bench(cls)
    try:
        bench.silent_for(1.0)
        got = bench.client.recv(0.2)
        got += bench.client.recv(0.2)
        count = {t: sum(m.get_type() == t for m in got)
                 for t in ("ATTITUDE", "LOCAL_POSITION_NED")}
        # the boot publication at t = 0 sends every stream once; then LOCAL_POSITION_NED on
        # its own grid, 3 ms off the attitude's
        assert count == {"ATTITUDE": 100, "LOCAL_POSITION_NED": 31}
    finally:
        bench.close()


# -- v1.13 -----------------------------------------------------------------------------------

def test_v113_offboard_needs_the_actuator_target_stream(v113: Bench) -> None:
    assert v113.offboard() == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert v113.texts() == ["Switching to Offboard is currently not available"]
    v113.deliver(v113.target(CUT))  # publishes offboard_control_mode (actuator = true)
    assert v113.offboard() == M.MAV_RESULT_ACCEPTED
    assert v113.arm() == M.MAV_RESULT_ACCEPTED
    v113.deliver(v113.target(TRIM))
    assert applied(v113) == TRIM  # group 0 drives the outputs in OFFBOARD
    v113.deliver(v113.target((0.5, 0.5, 2.0, -0.25, 0.0, 0.0)))  # PX4's mixer would clamp;
    assert applied(v113) == TRIM and v113.fc.counters.rejected["range"] == 1  # the SITL refuses


def test_v113_do_set_actuator_is_acked_but_drives_none_of_the_six_outputs(v113: Bench) -> None:
    v113.deliver(v113.target(CUT))
    assert v113.offboard() == M.MAV_RESULT_ACCEPTED and v113.arm() == M.MAV_RESULT_ACCEPTED
    assert v113.ack(M.MAV_CMD_DO_SET_ACTUATOR, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5, 0.0) == \
        M.MAV_RESULT_ACCEPTED
    assert applied(v113) == CUT  # AUX1-3 of group 3 on v1.13, not these outputs
    # ... and DO_SET_ACTUATOR alone is no offboard signal: OFFBOARD is lost after COM_OF_LOSS_T
    v113.run_for(0.6, lambda: [v113.actuator_set((0.0,) * 6)])
    assert v113.fc.status.failsafe_active


def test_v113_offboard_loss_takes_the_com_obl_act_action_after_com_of_loss_t(v113: Bench
                                                                             ) -> None:
    assert v113.param_set("COM_OF_LOSS_T", 0.2, integer=False).param_value == \
        pytest.approx(0.2)
    assert v113.param_set("COM_OBL_ACT", 1).param_value == bytewise(1)  # Hold
    v113.deliver(v113.target(CUT))
    assert v113.offboard() == M.MAV_RESULT_ACCEPTED and v113.arm() == M.MAV_RESULT_ACCEPTED
    v113.run_for(0.1, lambda: [v113.target(TRIM)])
    v113.silent_for(0.15)
    assert not v113.fc.status.failsafe_active  # 0.15 s < COM_OF_LOSS_T
    v113.silent_for(0.1)
    assert v113.fc.status.failsafe_active and v113.fc.counters.failsafes == 1
    assert "Failsafe: offboard lost, hold-trim" in v113.texts()
    assert v113.fc.status.armed and v113.fc.outputs.applied[2:] == (0.0,) * 4  # level trim
    v113.param_set("COM_OBL_ACT", 4)  # Lockdown: the outputs to their disarmed values
    v113.deliver(v113.target(TRIM))  # regained
    assert not v113.fc.status.failsafe_active
    v113.silent_for(0.3)
    assert not v113.fc.status.armed and applied(v113) == CUT


@pytest.mark.parametrize(("value", "armed", "outputs"), [
    (-1, True, TRIM),  # Disabled: no failsafe, the last command stays
    (0, False, CUT),  # Land: the descent loop, on the ground at once: landed, disarmed
    (1, True, "trim"),  # Hold: the level hover trim
    (3, False, CUT),  # Terminate
    (4, False, CUT),  # Lockdown
])
def test_v113_each_com_obl_act_value(v113: Bench, value: int, armed: bool,
                                     outputs: object) -> None:
    v113.param_set("COM_OBL_ACT", value)
    v113.deliver(v113.target(CUT))
    assert v113.offboard() == M.MAV_RESULT_ACCEPTED and v113.arm() == M.MAV_RESULT_ACCEPTED
    v113.deliver(v113.target(TRIM))
    v113.silent_for(0.6)
    assert v113.fc.status.failsafe_active == (value != -1)
    assert v113.fc.status.armed == armed
    if outputs == "trim":
        hover = v113.fc.failsafe.hover
        assert applied(v113) == tuple(round(v, 6) for v in (hover, hover, 0, 0, 0, 0))
    else:
        assert applied(v113) == outputs


def test_v113_boots_with_the_documented_rc_loss_exception_over_px4s_defaults(
        v113: Bench) -> None:
    """COM_RCL_EXCEPT boots at the README's 4 (bit 2 Offboard), PX4's default 0; NAV_RCL_ACT
    at PX4's 2 Return (docs/firmware/px4.md PX4-RC-4)."""
    from sitl.flight_controller.px4_params import v113_params

    defaults = {p.name: p for p in v113_params(v113.fc.config, SYSTEM_ID)}
    assert defaults["COM_RCL_EXCEPT"].default == 0 and defaults["NAV_RCL_ACT"].default == 2
    assert v113.fc.params["COM_RCL_EXCEPT"] == 4 and v113.fc.params["NAV_RCL_ACT"] == 2


def test_v113_without_rc_and_px4s_default_offboard_is_the_rc_loss_action(v113: Bench) -> None:
    """PX4-RC-1/2/3: the switch is accepted, but the navigation state (HEARTBEAT) is
    NAV_RCL_ACT's AUTO.LAND and the companion's group 0 drives nothing."""
    assert v113.param_set("COM_RCL_EXCEPT", 0).param_value == bytewise(0)
    v113.deliver(v113.target(CUT))
    assert v113.offboard() == M.MAV_RESULT_ACCEPTED
    assert not v113.fc.status.mode.offboard and v113.fc.status.mode.name == "AUTO.LAND"
    v113.arm()
    v113.deliver(v113.target(TRIM))
    assert applied(v113) == CUT  # the actuator controls are dropped
    assert NO_RC_FAILSAFE not in v113.texts()  # enable_failsafe reports only when armed


def test_v113_armed_switch_to_offboard_without_rc_reports_the_failsafe(v113: Bench) -> None:
    v113.param_set("COM_RCL_EXCEPT", 0)
    v113.param_set("NAV_RCL_ACT", 3)  # Land
    assert v113.arm() == M.MAV_RESULT_ACCEPTED  # in Hold, on the ground
    v113.texts()
    v113.deliver(v113.target(CUT))
    assert v113.offboard() == M.MAV_RESULT_ACCEPTED
    assert NO_RC_FAILSAFE in v113.texts()
    assert not v113.fc.status.mode.offboard


def test_v113_the_offboard_bit_of_com_rcl_except_gives_offboard_without_rc(v113: Bench) -> None:
    v113.param_set("COM_RCL_EXCEPT", 0)
    v113.deliver(v113.target(CUT))
    v113.offboard()
    assert not v113.fc.status.mode.offboard
    assert v113.param_set("COM_RCL_EXCEPT", 4).param_value == bytewise(4)
    v113.deliver(v113.target(CUT))
    assert v113.offboard() == M.MAV_RESULT_ACCEPTED and v113.fc.status.mode.offboard
    assert v113.arm() == M.MAV_RESULT_ACCEPTED
    v113.deliver(v113.target(TRIM))
    assert applied(v113) == TRIM


# -- v1.14 -----------------------------------------------------------------------------------

def test_v114_ignores_set_actuator_control_target(v114: Bench) -> None:
    v114.client.send(v114.target(TRIM))
    for m in v114.link.recv(WAIT):
        v114.fc.handle(m, v114.fc.peers[0])
    assert v114.fc.counters.ignored == 1 and v114.fc.counters.obeyed == 0
    assert v114.fc.outputs.applied == CUT
    assert v114.offboard() == M.MAV_RESULT_TEMPORARILY_REJECTED  # it is no offboard signal
    assert v114.texts() == ["Switching to Offboard is currently not available"]


def test_v114_arming_needs_a_gcs_or_rc_unless_stick_input_is_disabled(v114: Bench) -> None:
    v114.deliver(v114.keepalive())
    assert v114.offboard() == M.MAV_RESULT_ACCEPTED
    assert v114.texts() == ["Mode OFFBOARD"]
    assert v114.param_set("COM_RC_IN_MODE", 3).param_value == bytewise(3)  # PX4's default
    assert v114.arm() == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert v114.texts() == ["Preflight Fail: No connection to the ground control station",
                            "Arming denied: Resolve system health failures first"]
    # a GCS heartbeat is a GCS connection (an onboard controller's is not)
    v114.deliver(v114.mav.heartbeat_encode(M.MAV_TYPE_ONBOARD_CONTROLLER,
                                           M.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    assert v114.arm() == M.MAV_RESULT_TEMPORARILY_REJECTED
    v114.texts()
    v114.deliver(v114.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    assert v114.arm() == M.MAV_RESULT_ACCEPTED


def test_v114_arming_in_offboard_needs_a_fresh_keepalive(v114: Bench) -> None:
    v114.deliver(v114.keepalive())
    assert v114.offboard() == M.MAV_RESULT_ACCEPTED
    assert v114.texts() == ["Mode OFFBOARD"]
    v114.run_for(0.6, lambda: [v114.actuator_set((-1.0,) * 6)])  # DO_SET_ACTUATOR alone
    assert v114.arm() == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert v114.texts() == ["No offboard signal",
                            "Arming denied: Resolve system health failures first"]
    v114.deliver(v114.keepalive())
    assert v114.arm() == M.MAV_RESULT_ACCEPTED
    assert px4_main_mode(v114.expect("HEARTBEAT", lambda m: m.base_mode
                                     & M.MAV_MODE_FLAG_SAFETY_ARMED).custom_mode) == \
        PX4_MAIN_OFFBOARD


def test_v114_do_set_actuator_is_acked_latched_and_clamped(v114: Bench) -> None:
    values = (0.0, 0.0, 0.5, -0.5, 0.25, -0.25)
    assert v114.ack(M.MAV_CMD_DO_SET_ACTUATOR, *values, 0.0) == M.MAV_RESULT_ACCEPTED
    assert applied(v114) == CUT  # disarmed: every output at its disarmed value
    v114.deliver(v114.keepalive())
    assert v114.offboard() == M.MAV_RESULT_ACCEPTED and v114.arm() == M.MAV_RESULT_ACCEPTED
    assert applied(v114) == from_actuator_set(values)  # latched before arming
    assert v114.ack(M.MAV_CMD_DO_SET_ACTUATOR, 3.0, -1.0, math.nan, 0.5, 0.5, 0.5, 0.0) == \
        M.MAV_RESULT_ACCEPTED  # PX4 ACKs without looking at the values
    assert applied(v114) == (1.0, 0.0, 0.0, 0.5, 0.5, 0.5)  # clamped; NaN: disarmed value
    assert v114.ack(M.MAV_CMD_DO_SET_ACTUATOR, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0) == \
        M.MAV_RESULT_ACCEPTED
    assert applied(v114) == (1.0, 0.0, 0.0, 0.5, 0.5, 0.5)  # index 1: another actuator set
    # COMMAND_INT: PX4 divides x and y (params 5, 6) by 1e7
    v114.deliver(v114.mav.command_int_encode(SYSTEM_ID, COMPONENT_ID, 0,
                                             M.MAV_CMD_DO_SET_ACTUATOR, 0, 0, 0.0, 0.0, 0.5,
                                             0.5, 5_000_000, -5_000_000, 0.0))
    assert applied(v114) == (0.5, 0.5, 0.5, 0.5, 0.5, -0.5)


def test_v114_outputs_follow_only_their_output_function(v114: Bench) -> None:
    v114.deliver(v114.keepalive())
    assert v114.offboard() == M.MAV_RESULT_ACCEPTED and v114.arm() == M.MAV_RESULT_ACCEPTED
    v114.deliver(v114.actuator_set((0.0, 0.0, 0.5, 0.5, 0.5, 0.5)))
    assert v114.param_set("PWM_MAIN_FUNC3", 0).param_value == bytewise(0)  # Disabled
    assert applied(v114) == (0.5, 0.5, 0.0, 0.5, 0.5, 0.5)
    v114.param_set("PWM_MAIN_FUNC3", 306)  # output 3 follows actuator set 6
    v114.deliver(v114.actuator_set((0.0, 0.0, 0.5, 0.5, 0.5, -0.75)))
    assert applied(v114) == (0.5, 0.5, -0.75, 0.5, 0.5, -0.75)


def test_v114_prearm_always_drives_actuator_set_outputs_while_disarmed(v114: Bench) -> None:
    v114.deliver(v114.actuator_set((0.0, 0.0, 0.5, 0.5, 0.5, 0.5)))
    assert applied(v114) == CUT
    v114.param_set("COM_PREARM_MODE", 2)  # Always
    assert applied(v114) == (0.5, 0.5, 0.5, 0.5, 0.5, 0.5)
    # ... and a Disarm failsafe does not stop them
    v114.param_set("COM_OBL_RC_ACT", 7)
    v114.deliver(v114.keepalive())
    assert v114.offboard() == M.MAV_RESULT_ACCEPTED and v114.arm() == M.MAV_RESULT_ACCEPTED
    v114.silent_for(0.6)
    assert not v114.fc.status.armed and applied(v114) == (0.5, 0.5, 0.5, 0.5, 0.5, 0.5)


def test_v114_companion_loss_keeps_the_outputs_latched_unless_the_action_disarms(v114: Bench
                                                                                ) -> None:
    v114.param_set("COM_OBL_RC_ACT", 4)  # Land: PX4's own controllers reach no output
    v114.deliver(v114.keepalive())
    assert v114.offboard() == M.MAV_RESULT_ACCEPTED and v114.arm() == M.MAV_RESULT_ACCEPTED
    v114.deliver(v114.actuator_set((0.2, 0.2, 0.5, 0.5, 0.0, 0.0)))
    latched = applied(v114)
    v114.silent_for(0.6)
    assert v114.fc.status.failsafe_active and v114.fc.status.armed
    assert v114.fc.status.mode.landing  # AUTO.LAND ...
    assert applied(v114) == latched  # ... and the outputs still carry the last command
    v114.deliver(v114.keepalive())  # the signal is back: OFFBOARD again
    assert not v114.fc.status.failsafe_active and v114.fc.status.mode.offboard
    v114.param_set("COM_OBL_RC_ACT", 7)  # Disarm
    v114.deliver(v114.keepalive())
    v114.silent_for(0.45)
    assert v114.fc.status.armed and applied(v114) == latched  # COM_OF_LOSS_T (0.5 s) not over
    v114.silent_for(0.1)
    assert not v114.fc.status.armed and applied(v114) == CUT  # every output disarmed
    assert "Failsafe: no offboard signal, Disarm" in v114.texts()


@pytest.mark.parametrize(("value", "mode"), [
    (0, "POSCTL"), (1, "ALTCTL"), (2, "STABILIZED"), (3, "AUTO.RTL"), (4, "AUTO.LAND"),
    (5, "AUTO.LOITER"), (6, None), (7, None)])
def test_v114_each_com_obl_rc_act_value(v114: Bench, value: int, mode: str | None) -> None:
    v114.param_set("COM_OBL_RC_ACT", value)
    v114.deliver(v114.keepalive())
    assert v114.offboard() == M.MAV_RESULT_ACCEPTED and v114.arm() == M.MAV_RESULT_ACCEPTED
    v114.deliver(v114.actuator_set((0.2, 0.2, 0.5, 0.5, 0.0, 0.0)))
    latched = applied(v114)
    v114.silent_for(0.6)
    assert v114.fc.status.failsafe_active
    if mode is None:  # Terminate, Disarm: every output to its disarmed value
        assert not v114.fc.status.armed and applied(v114) == CUT
    else:  # another navigation mode; the actuator-set outputs keep the last command
        assert v114.fc.status.armed and v114.fc.status.mode.name == mode
        assert applied(v114) == latched
