"""autopilot.flight.phases: the flight's phase machine driven by synthetic events.

No sockets and no flight controller: a real :class:`CommandClient` sends into a list, the test
answers with COMMAND_ACKs built with pymavlink's dialect, feeds HEARTBEATs and states, and moves
the wall clock by hand.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

import pytest
from processes import ROOT

from autopilot.flight.errors import FlightError
from autopilot.flight.flight_config import FlightConfig
from autopilot.flight.phases import (
    PHASE_TIMEOUT_S,
    SETPOINTS_BEFORE_OFFBOARD,
    FlightPhases,
    Phase,
)
from autopilot.link.command_client import CommandClient, CommandError, CommandResult
from autopilot.mission.schema import Mission, load_mission
from autopilot.types import VehicleState
from autopilot.wire.endpoint import mavlink
from autopilot.wire.protocol import (
    COPTER_LAND,
    FORCE_ARM_DISARM,
    PX4_AUTO_LAND,
    PX4_MAIN_AUTO,
    PX4_MAIN_OFFBOARD,
    px4_custom_mode,
)

pytestmark = pytest.mark.unit

M = mavlink
COPTER_STABILIZE = 0  # ArduCopter's boot mode (mode.h)
ARM, MODE = M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_DO_SET_MODE
INTERVAL = M.MAV_CMD_SET_MESSAGE_INTERVAL
REQUEST, VERSION = M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION
PX4_1_14_0 = 0x010E00FF  # AUTOPILOT_VERSION.flight_sw_version of PX4 v1.14.0 (official)
CUSTOM = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
ACCEPTED = M.MAV_RESULT_ACCEPTED
DT = 0.004  # s between states (250 Hz)
MISSION_FILE = ROOT / "mission_files" / "pitch_hover_30.yaml"


@pytest.fixture(scope="module")
def mission() -> Mission:
    return load_mission(MISSION_FILE)


class Rig:
    """A phase machine with its command client, fed and watched by the test."""

    def __init__(self, mission: Mission, offboard_mode: bool = True,
                 config: FlightConfig | None = None,
                 firmware: Callable[..., str | None] | None = None) -> None:
        self.mission = mission
        self.now = 0.0  # s, wall clock
        self.t = 0.0  # s, state time
        self.sent: list = []  # COMMAND_LONGs (PARAM_REQUEST_READs: param_requests)
        self.param_requests: list = []
        self.texts: list = []  # STATUSTEXTs the phases sent
        self.events: list[str] = []
        self.thrust_share = 0.9  # commanded thrust / weight: below it, as a landing commands
        # the FC's answers to PARAM_REQUEST_READ: the documented PX4 setup
        # (docs/real-flight-controllers.md); a name missing here is never answered
        self.fc_params: dict[str, int] = {"COM_RCL_EXCEPT": 4, "COM_RC_IN_MODE": 4}
        self.commands = CommandClient(self._send, target_system=1, target_component=1,
                                      system=1, component=M.MAV_COMP_ID_ONBOARD_COMPUTER,
                                      clock=lambda: self.now)
        self.phases = FlightPhases(mission, config or FlightConfig(), self.commands,
                                   offboard_mode=offboard_mode, note=self.events.append,
                                   clock=lambda: self.now, say=self.texts.append,
                                   firmware=firmware)

    def _send(self, msg) -> None:
        if msg.get_type() != "PARAM_REQUEST_READ":
            self.sent.append(msg)
            return
        self.param_requests.append(msg.param_id)
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
        if name in self.fc_params:  # PX4's bytewise int32
            value = struct.unpack("<f", struct.pack("<i", self.fc_params[name]))[0]
            self.phases.firmware.take(M.MAVLink_param_value_message(
                name.encode(), value, M.MAV_PARAM_TYPE_INT32, 2, 0))

    def heartbeat(self, custom_mode: int = 0,
                  autopilot: int = M.MAV_AUTOPILOT_PX4) -> None:
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED if custom_mode else 0
        self.phases.on_heartbeat(M.MAVLink_heartbeat_message(
            M.MAV_TYPE_QUADROTOR, autopilot, base, custom_mode, M.MAV_STATE_STANDBY, 3))

    def state(self, z: float | None = None, vz: float = 0.0) -> None:
        """The next state, 4 ms after the last; ``z`` None: on the ground at ``initial``
        until the mission starts, then 2 m above it."""
        self.t += DT
        start = self.mission.initial.position
        default_z = start[2] if self.phases.t_start is None else start[2] - 2.0
        pos = (start[0], start[1], default_z if z is None else z)
        self.phases.thrust_share = self.thrust_share
        self.phases.on_state(VehicleState(self.t, pos, (0.0, 0.0, vz), (0.0, 0.0, 0.0),
                                          (0.0, 0.0, 0.0)))

    def skip_to(self, mission_time: float) -> None:
        """Move the state clock so that the next state is at ``mission_time`` [s]."""
        assert self.phases.t_start is not None, "not armed yet"
        self.t = self.phases.t_start + mission_time - DT

    def states_while(self, going_on: Callable[[], bool], z: float | None = None,
                     limit: int = 1000) -> None:
        """States (all at ``z``) while ``going_on()``; fail after ``limit`` of them."""
        for _ in range(limit):
            if not going_on():
                return
            self.state(z)
        raise AssertionError(f"still {self.phases.phase} after {limit} states")

    def ack(self, command: int, result: int = ACCEPTED) -> None:
        self.commands.on_ack(M.MAVLink_command_ack_message(
            command, result, 0, 0, 1, M.MAV_COMP_ID_ONBOARD_COMPUTER))

    def version(self, flight_sw_version: int = PX4_1_14_0) -> None:
        """The FC's answer to the version request: its ACK, then AUTOPILOT_VERSION."""
        self.ack(REQUEST)
        self.phases.firmware.on_autopilot_version(M.MAVLink_autopilot_version_message(
            0, flight_sw_version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0))

    def sent_commands(self) -> list[tuple[int, float, float]]:
        """(command, param1, param2) of every COMMAND_LONG sent so far."""
        return [(m.command, m.param1, m.param2) for m in self.sent]

    def to_offboard(self) -> None:
        self.heartbeat()
        self.state()
        self.ack(INTERVAL)
        self.ack(INTERVAL)
        self.version()
        self.state()
        assert self.phases.phase is Phase.OFFBOARD

    def to_flying(self) -> None:
        self.to_offboard()
        self.states_while(lambda: not self.commands.waiting(MODE))
        self.ack(MODE)
        self.state()
        self.ack(ARM)
        self.state()
        assert self.phases.phase is Phase.FLYING

    def to_disarming(self) -> None:
        self.to_flying()
        self.skip_to(self.mission.duration + DT / 2)
        self.state()
        self.state()
        assert self.phases.phase is Phase.LANDING
        start_z = self.mission.initial.position[2]
        self.states_while(lambda: self.phases.phase is Phase.LANDING, z=start_z)


def test_servo_feedback_is_asked_for_last_and_a_refusal_is_an_event(mission):
    rig = Rig(mission, config=FlightConfig(servo_feedback_hz=250.0))
    rig.heartbeat()
    rig.state()
    intervals = [c for c in rig.sent_commands() if c[0] == INTERVAL]
    assert intervals[-1] == (INTERVAL, M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS, 4000)
    rig.ack(INTERVAL)
    rig.ack(INTERVAL)
    rig.version()
    rig.state()
    assert rig.phases.phase is Phase.SETUP  # its answer is still awaited
    rig.ack(INTERVAL, M.MAV_RESULT_DENIED)  # a firmware without it (the SITL's ArduCopter)
    rig.state()
    assert rig.phases.phase is Phase.OFFBOARD
    assert rig.events[-2:] == ["servo feedback (ACTUATOR_OUTPUT_STATUS) refused: DENIED",
                               "streams at 250 Hz"]


def test_a_flight_goes_through_every_phase(mission) -> None:
    rig = Rig(mission)
    interval_us = int(round(1e6 / mission.controller.rate_hz))
    assert rig.phases.phase is Phase.CONNECT
    rig.state()  # state before the FC's HEARTBEAT: answered, nothing asked
    assert rig.sent == [] and rig.phases.phase is Phase.CONNECT
    rig.heartbeat()
    assert rig.phases.phase is Phase.SETUP and rig.events == ["flight controller found"]
    rig.state()
    rig.state()  # still waiting: not asked twice
    assert rig.sent_commands() == [(INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, interval_us),
                                   (INTERVAL, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, interval_us),
                                   (REQUEST, VERSION, 0)]
    rig.ack(INTERVAL)
    rig.ack(INTERVAL)
    rig.state()
    assert rig.phases.phase is Phase.SETUP  # the firmware version is still awaited
    rig.version()
    rig.state()
    assert rig.phases.phase is Phase.OFFBOARD and rig.events[-3:] == [
        "firmware PX4 1.14.0", "FC parameters COM_RCL_EXCEPT=4, COM_RC_IN_MODE=4",
        "streams at 250 Hz"]
    while rig.phases.answered < SETPOINTS_BEFORE_OFFBOARD:  # PX4 wants setpoints first
        rig.state()
        assert rig.sent_commands()[-1][0] == REQUEST
    rig.state()
    assert rig.sent_commands()[-1] == (MODE, CUSTOM, PX4_MAIN_OFFBOARD)
    rig.ack(MODE)
    rig.state()
    assert rig.phases.phase is Phase.ARMING and rig.sent_commands()[-1] == (ARM, 1, 0)
    rig.state()
    assert rig.phases.phase is Phase.ARMING and rig.phases.mission_time(
        VehicleState(rig.t, (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0))) == 0.0
    rig.ack(ARM)
    rig.state()
    armed_at = rig.t
    assert rig.phases.phase is Phase.FLYING and rig.phases.flying
    assert rig.phases.t_start == armed_at and rig.events[-1] == "armed: mission starts"
    rig.t = armed_at + mission.duration - DT
    rig.state()  # the last segment's last instant
    assert rig.phases.phase is Phase.FLYING
    rig.state()
    assert rig.phases.phase is Phase.LANDING and rig.phases.flying
    start_z = mission.initial.position[2]
    rig.state(z=start_z, vz=0.5)  # at the start height but still moving: not landed
    touchdown = rig.t + DT
    rig.states_while(lambda: rig.phases.phase is Phase.LANDING, z=start_z)
    hold = FlightConfig().landed_hold_s
    assert hold <= rig.t - touchdown < hold + 2 * DT
    assert rig.events[-1] == "touchdown: disarming" and rig.sent_commands()[-1] == (ARM, 0, 0)
    rig.ack(ARM)
    rig.state()
    assert rig.phases.phase is Phase.DONE and rig.events[-1] == "disarmed"
    assert not rig.phases.flying and len(rig.sent) == 6


def test_a_refused_stream_request_stops_the_flight(mission) -> None:
    rig = Rig(mission)
    rig.heartbeat()
    rig.state()
    rig.ack(INTERVAL)
    rig.ack(INTERVAL, M.MAV_RESULT_DENIED)
    with pytest.raises(CommandError) as err:
        rig.state()
    assert err.value.result is CommandResult.DENIED and err.value.command == INTERVAL
    assert "stream rate request: DENIED" in str(err.value)


def test_refused_offboard_mode_stops_the_flight(mission) -> None:
    rig = Rig(mission)
    rig.to_offboard()
    rig.states_while(lambda: not rig.commands.waiting(MODE))
    rig.ack(MODE, M.MAV_RESULT_TEMPORARILY_REJECTED)
    with pytest.raises(CommandError, match="^offboard mode refused: TEMPORARILY_REJECTED$"):
        rig.state()


def test_refused_arming_carries_the_flight_controllers_reason(mission) -> None:
    rig = Rig(mission)
    rig.to_offboard()
    rig.states_while(lambda: not rig.commands.waiting(MODE))
    rig.ack(MODE)
    rig.state()
    rig.commands.on_text("Arming denied: no offboard actuator stream")
    rig.ack(ARM, M.MAV_RESULT_TEMPORARILY_REJECTED)
    with pytest.raises(CommandError) as err:
        rig.state()
    assert err.value.result is CommandResult.TEMPORARILY_REJECTED
    assert str(err.value) == ("arming refused: TEMPORARILY_REJECTED "
                              "(FC: Arming denied: no offboard actuator stream)")


def test_a_refused_disarm_is_forced_once(mission) -> None:
    rig = Rig(mission)
    rig.to_disarming()
    rig.ack(ARM, M.MAV_RESULT_DENIED)
    rig.state()
    assert rig.events[-1] == "disarm refused (DENIED): forcing"
    assert rig.sent_commands()[-1] == (ARM, 0, FORCE_ARM_DISARM)
    assert rig.phases.phase is Phase.DISARMING
    rig.ack(ARM)
    rig.state()
    assert rig.phases.phase is Phase.DONE


def test_a_disarm_refused_even_when_forced_stops_the_flight(mission) -> None:
    rig = Rig(mission)
    rig.to_disarming()
    rig.ack(ARM, M.MAV_RESULT_DENIED)
    rig.state()
    rig.commands.on_text("Disarming denied: not landed")
    rig.ack(ARM, M.MAV_RESULT_DENIED)
    with pytest.raises(CommandError, match=r"^disarm refused even when forced: DENIED "
                                           r"\(FC: Disarming denied: not landed\)$"):
        rig.state()


def test_no_touchdown_within_the_land_timeout_is_reported_once_and_never_disarms(
        mission) -> None:
    rig = Rig(mission)
    rig.to_flying()
    rig.skip_to(mission.duration + DT / 2)
    rig.state()  # landing, hovering 2 m up from here on
    rig.skip_to(mission.duration + FlightConfig().land_timeout_s - DT / 2)
    rig.state()
    assert rig.texts == []
    sent = len(rig.sent)
    for _ in range(500):  # 2 s more in the air
        rig.state()
    assert rig.phases.phase is Phase.LANDING
    assert len(rig.sent) == sent  # no disarm, forced or not
    assert [e for e in rig.events if "no touchdown" in e] == [
        "no touchdown 15 s after landing began: still landing; not disarming in the air "
        "(take over, or disarm when down)"]
    assert [m.text for m in rig.texts] == ["Companion: no touchdown, still landing"]
    rig.states_while(lambda: rig.phases.phase is Phase.LANDING, z=mission.initial.position[2])
    assert rig.events[-1] == "touchdown: disarming"  # down at last: a normal disarm
    assert rig.sent_commands()[-1] == (ARM, 0, 0)


def test_at_the_ground_with_thrust_at_the_weight_is_not_a_touchdown(mission) -> None:
    """Near the ground and still, but holding itself up: it may lift off again."""
    rig = Rig(mission)
    rig.to_flying()
    rig.skip_to(mission.duration + DT / 2)
    rig.state()
    rig.thrust_share = 1.0
    for _ in range(500):
        rig.state(z=mission.initial.position[2])
    assert rig.phases.phase is Phase.LANDING
    rig.thrust_share = 0.99
    rig.states_while(lambda: rig.phases.phase is Phase.LANDING, z=mission.initial.position[2])
    assert rig.events[-1] == "touchdown: disarming"


@pytest.mark.parametrize("landed_state", [M.MAV_LANDED_STATE_IN_AIR,
                                          M.MAV_LANDED_STATE_LANDING])
def test_the_flight_controllers_land_detector_overrules_the_measured_touchdown(
        mission, landed_state) -> None:
    rig = Rig(mission)
    rig.to_flying()
    rig.skip_to(mission.duration + DT / 2)
    rig.state()
    rig.phases.on_extended_sys_state(M.MAVLink_extended_sys_state_message(0, landed_state))
    for _ in range(500):  # measured: at the start height, still, thrust below the weight
        rig.state(z=mission.initial.position[2])
    assert rig.phases.phase is Phase.LANDING
    rig.phases.on_extended_sys_state(
        M.MAVLink_extended_sys_state_message(0, M.MAV_LANDED_STATE_ON_GROUND))
    rig.states_while(lambda: rig.phases.phase is Phase.LANDING)  # 2 m up by our measure
    assert rig.events[-1] == "touchdown: disarming"


def test_an_old_or_pre_flight_land_detector_verdict_is_not_a_touchdown(mission) -> None:
    """ON_GROUND sent before take-off, or not repeated for a few seconds, says nothing."""
    from autopilot.flight.phases import FC_LANDED_FRESH_S

    rig = Rig(mission)
    rig.to_offboard()
    rig.phases.on_extended_sys_state(
        M.MAVLink_extended_sys_state_message(0, M.MAV_LANDED_STATE_ON_GROUND))
    rig.states_while(lambda: not rig.commands.waiting(MODE))
    rig.ack(MODE)
    rig.state()
    rig.ack(ARM)
    rig.state()
    rig.skip_to(mission.duration + DT / 2)
    rig.state()
    for _ in range(500):  # landing, 2 m up by our measure
        rig.state()
    assert rig.phases.phase is Phase.LANDING and rig.phases.fc_landed is None
    rig.phases.on_extended_sys_state(
        M.MAVLink_extended_sys_state_message(0, M.MAV_LANDED_STATE_IN_AIR))
    rig.now += FC_LANDED_FRESH_S + 0.1  # then silence: the measured state decides again
    assert rig.phases.fc_landed is None
    rig.states_while(lambda: rig.phases.phase is Phase.LANDING, z=mission.initial.position[2])
    assert rig.events[-1] == "touchdown: disarming"


@pytest.mark.parametrize("phase", [Phase.SETUP, Phase.OFFBOARD, Phase.ARMING])
def test_a_phase_without_progress_times_out(mission, phase) -> None:
    rig = Rig(mission)
    rig.heartbeat()
    rig.state()
    if phase is not Phase.SETUP:
        rig.ack(INTERVAL)
        rig.ack(INTERVAL)
        rig.version()
        rig.state()
    if phase is Phase.ARMING:
        for _ in range(SETPOINTS_BEFORE_OFFBOARD):
            rig.state()
        rig.ack(MODE)
        rig.state()
    assert rig.phases.phase is phase
    entered = rig.now
    rig.now = entered + PHASE_TIMEOUT_S
    rig.phases.check_progress(rig.now)  # at the limit: still fine
    rig.now = entered + PHASE_TIMEOUT_S + 0.01
    with pytest.raises(FlightError, match=f"no progress in phase '{phase.value}' for 15 s"):
        rig.phases.check_progress(rig.now)


def test_connecting_and_flying_have_no_phase_watchdog(mission) -> None:
    rig = Rig(mission)
    rig.phases.check_progress(rig.now + 10 * PHASE_TIMEOUT_S)  # connect: its own timeout
    rig.to_flying()
    rig.phases.check_progress(rig.now + 10 * PHASE_TIMEOUT_S)


def test_the_rc_override_profile_arms_without_a_mode_change(mission) -> None:
    rig = Rig(mission, offboard_mode=False)
    rig.to_offboard()
    rig.states_while(lambda: rig.phases.phase is Phase.OFFBOARD, limit=20)
    assert rig.phases.answered == SETPOINTS_BEFORE_OFFBOARD + 1
    assert rig.events[-1] == "RC passthrough: no mode change"
    assert [c for c, _, _ in rig.sent_commands()] == [INTERVAL, INTERVAL, REQUEST, ARM]


def test_a_flight_controller_already_in_offboard_is_not_asked_again(mission) -> None:
    rig = Rig(mission)
    rig.to_offboard()
    rig.heartbeat(px4_custom_mode(PX4_MAIN_OFFBOARD))
    assert rig.phases.offboard
    rig.states_while(lambda: rig.phases.phase is Phase.OFFBOARD, limit=20)
    assert rig.events[-1] == "offboard"
    assert MODE not in [c for c, _, _ in rig.sent_commands()]


def test_an_abort_with_disarm_forces_the_disarm_at_once(mission) -> None:
    rig = Rig(mission)
    rig.to_flying()
    rig.state()
    rig.phases.abort(VehicleState(rig.t, (0, 0, -2), (0, 0, 0), (0, 0, 0), (0, 0, 0)),
                     "disarm")
    assert rig.phases.phase is Phase.DISARMING and rig.events[-1] == "abort: forced disarm"
    assert rig.sent_commands()[-1] == (ARM, 0, FORCE_ARM_DISARM)


def test_an_abort_with_land_hands_over_to_the_flight_controllers_landing(mission) -> None:
    rig = Rig(mission)
    rig.to_flying()
    rig.heartbeat(px4_custom_mode(PX4_MAIN_OFFBOARD))  # armed below
    rig.phases.armed = True
    rig.phases.abort(VehicleState(rig.t, (0, 0, -2), (0, 0, 0), (0, 0, 0), (0, 0, 0)), "land")
    assert rig.phases.phase is Phase.ABORTING and rig.phases.abort_action == "land"
    assert rig.sent[-1].command == MODE
    assert (rig.sent[-1].param2, rig.sent[-1].param3) == (PX4_MAIN_AUTO, PX4_AUTO_LAND)
    rig.state()
    assert rig.phases.phase is Phase.ABORTING
    rig.heartbeat(px4_custom_mode(PX4_MAIN_AUTO, PX4_AUTO_LAND))  # landed and disarmed
    assert rig.phases.phase is Phase.DONE
    assert rig.events[-1] == "disarmed by the flight controller"


def test_an_abort_with_land_on_arducopter_asks_for_its_land_mode(mission) -> None:
    rig = Rig(mission)
    rig.to_flying()
    rig.heartbeat(COPTER_STABILIZE, autopilot=M.MAV_AUTOPILOT_ARDUPILOTMEGA)
    rig.phases.armed = True
    rig.phases.abort(VehicleState(rig.t, (0, 0, -2), (0, 0, 0), (0, 0, 0), (0, 0, 0)), "land")
    assert rig.sent[-1].command == MODE
    assert (rig.sent[-1].param1, rig.sent[-1].param2) == (M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                                          COPTER_LAND)  # not PX4's AUTO (4)


@pytest.mark.parametrize("touchdown", [True, False])
def test_an_abort_with_hold_trim_disarms_on_touchdown_only(mission, touchdown):
    rig = Rig(mission)
    rig.to_flying()
    rig.skip_to(3.0)
    rig.state()
    rig.phases.abort(VehicleState(rig.t, (0, 0, -2), (0, 0, 0), (0, 0, 0), (0, 0, 0)),
                     "hold-trim")
    assert rig.phases.phase is Phase.ABORTING
    if touchdown:
        rig.states_while(lambda: rig.phases.phase is Phase.ABORTING,
                         z=mission.initial.position[2])
        assert rig.events[-1] == "touchdown: disarming"
        assert rig.phases.phase is Phase.DISARMING
    else:
        rig.skip_to(3.0 + FlightConfig().land_timeout_s + DT)
        rig.state()
        rig.state()
        assert "no touchdown" in rig.events[-1]
        assert rig.phases.phase is Phase.ABORTING


def _pinned(mission: Mission) -> Mission:
    import dataclasses

    from autopilot.mission.start import StartRule
    return dataclasses.replace(mission, start=StartRule(frame="absolute"))


def test_a_pinned_mission_is_refused_before_the_mode_change_naming_the_offset(mission) -> None:
    from autopilot.flight.errors import StartRefused

    rig = Rig(_pinned(mission))
    rig.heartbeat()
    rig.t += DT
    rig.ack(INTERVAL)
    rig.ack(INTERVAL)
    rig.version()
    with pytest.raises(StartRefused, match=r"^start is 2\.50 m N, 0\.00 m E, 0\.00 m D and "
                                           r"40 deg yaw from the mission's initial pose"):
        rig.phases.on_state(VehicleState(rig.t, (2.5, 0.0, 0.0), (0.0, 0.0, 0.0),
                                         (0.0, 0.0, 0.7), (0.0, 0.0, 0.0)))
    assert [c for c, _, _ in rig.sent_commands()] == [INTERVAL, INTERVAL, REQUEST]  # no mode/arm


def test_a_pinned_mission_at_its_initial_pose_arms_and_records_the_start(mission) -> None:
    rig = Rig(_pinned(mission))
    rig.to_flying()
    start = mission.initial.position
    assert rig.phases.start is not None and rig.phases.start.position == start


def test_streams_are_asked_for_at_the_heartbeat_before_any_state(mission) -> None:
    """A real FC may send no LOCAL_POSITION_NED until asked: the request cannot wait for a
    state; the position may be asked for at its own rate."""
    rig = Rig(mission, config=FlightConfig(position_rate_hz=125.0))
    rig.heartbeat()
    assert rig.sent_commands() == [(INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 4000),
                                   (INTERVAL, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 8000),
                                   (REQUEST, VERSION, 0)]
    rig.heartbeat()  # not asked again
    assert len(rig.sent) == 3
    rig.ack(INTERVAL)
    rig.ack(INTERVAL)
    rig.version()
    rig.state()
    assert rig.phases.phase is Phase.OFFBOARD


# -- the firmware version ------------------------------------------------------------------

PX4_1_13_3 = 0x010D03FF


def _setup_answered(rig: Rig) -> None:
    """The FC found and its two stream requests accepted; the version request open."""
    rig.heartbeat()
    rig.state()
    rig.ack(INTERVAL)
    rig.ack(INTERVAL)


def test_px4_113_is_refused_for_px4_actuator_set_before_the_mode_change(mission) -> None:
    from autopilot.flight.errors import FirmwareRefused
    from autopilot.wire.output_profiles import Px4ActuatorSet

    rig = Rig(mission, firmware=Px4ActuatorSet.firmware_refusal)
    _setup_answered(rig)
    # PX4's order: the message before its ACK (mavlink_receiver.cpp)
    rig.phases.firmware.on_autopilot_version(M.MAVLink_autopilot_version_message(
        0, PX4_1_13_3, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0))
    with pytest.raises(FirmwareRefused, match=r"^px4-actuator-set needs PX4 v1\.14 or newer "
                                              r".*runs PX4 v1\.13\.3: use --output "
                                              r"actuator-target$"):
        rig.state()
    assert rig.events[-1] == "firmware PX4 1.13.3" and rig.phases.firmware.label == "PX4 1.13.3"
    assert [c for c, _, _ in rig.sent_commands()] == [INTERVAL, INTERVAL, REQUEST]  # no arm


def test_px4_114_and_other_firmwares_fly_px4_actuator_set(mission) -> None:
    from autopilot.wire.output_profiles import Px4ActuatorSet

    for autopilot, raw in ((M.MAV_AUTOPILOT_PX4, PX4_1_14_0),
                           (M.MAV_AUTOPILOT_ARDUPILOTMEGA, PX4_1_13_3)):  # not PX4: no check
        rig = Rig(mission, firmware=Px4ActuatorSet.firmware_refusal)
        rig.heartbeat(autopilot=autopilot)
        rig.state()
        rig.ack(INTERVAL)
        rig.ack(INTERVAL)
        rig.version(raw)
        rig.state()
        assert rig.phases.phase is Phase.OFFBOARD


@pytest.mark.parametrize(("answer", "why"), [
    (M.MAV_RESULT_UNSUPPORTED, "REQUEST_MESSAGE AUTOPILOT_VERSION UNSUPPORTED"),
    (M.MAV_RESULT_DENIED, "REQUEST_MESSAGE AUTOPILOT_VERSION DENIED"),
    (None, "flight_sw_version 0x00000000"),  # answered with a zero version
])
def test_a_flight_controller_that_does_not_tell_its_version_is_flown(mission, answer,
                                                                     why) -> None:
    from autopilot.wire.output_profiles import Px4ActuatorSet

    rig = Rig(mission, firmware=Px4ActuatorSet.firmware_refusal)
    _setup_answered(rig)
    if answer is None:
        rig.version(0)
    else:
        rig.ack(REQUEST, answer)
    rig.state()
    assert rig.phases.phase is Phase.OFFBOARD and rig.phases.firmware.label == "unknown"
    assert f"firmware version unknown ({why}): flying on" in rig.events


def test_an_unanswered_version_request_is_retried_then_flown_as_unknown(mission) -> None:
    rig = Rig(mission)
    _setup_answered(rig)
    for _ in range(5):  # the command client's retries, 0.5 s apart, all unanswered
        rig.now += 0.5
        rig.commands.retry()
        rig.state()
        assert rig.phases.phase is Phase.SETUP
    assert [c for c, _, _ in rig.sent_commands()].count(REQUEST) == 6
    rig.now += 0.5
    rig.commands.retry()  # the sixth try unanswered: NO_ACK, not an error
    rig.state()
    assert rig.phases.phase is Phase.OFFBOARD
    assert "firmware version unknown (REQUEST_MESSAGE AUTOPILOT_VERSION NO_ACK): flying on" \
        in rig.events


def test_an_accepted_request_without_the_message_is_asked_again(mission) -> None:
    from autopilot.flight.fc_release import VERSION_REQUESTS, VERSION_WAIT_S

    rig = Rig(mission)
    _setup_answered(rig)
    for n in range(1, VERSION_REQUESTS + 1):
        rig.ack(REQUEST)  # accepted, but the AUTOPILOT_VERSION is lost
        rig.state()
        assert rig.phases.phase is Phase.SETUP
        rig.now += VERSION_WAIT_S
        rig.state()
        assert [c for c, _, _ in rig.sent_commands()].count(REQUEST) == min(
            n + 1, VERSION_REQUESTS)
    assert rig.phases.phase is Phase.OFFBOARD
    assert rig.events[-3] == (f"firmware version unknown (no AUTOPILOT_VERSION after "
                              f"{VERSION_REQUESTS} accepted requests): flying on")


# -- the setup parameters (PX4 RC loss, docs/firmware/px4.md PX4-RC-1..5) ----------------------

@pytest.mark.parametrize(("raw", "params", "refused"), [
    (PX4_1_13_3, {"COM_RCL_EXCEPT": 0, "COM_RC_IN_MODE": 4}, "PX4 1.13"),  # RC_IN_MODE no help
    (PX4_1_13_3, {"COM_RCL_EXCEPT": 4, "COM_RC_IN_MODE": 0}, None),
    (PX4_1_13_3, {"COM_RCL_EXCEPT": 7, "COM_RC_IN_MODE": 0}, None),  # other bits are fine
    (PX4_1_14_0, {"COM_RCL_EXCEPT": 0, "COM_RC_IN_MODE": 3}, "PX4 may take"),  # cautious
    (PX4_1_14_0, {"COM_RCL_EXCEPT": 0, "COM_RC_IN_MODE": 4}, None),
    (PX4_1_14_0, {"COM_RCL_EXCEPT": 4, "COM_RC_IN_MODE": 3}, None),
    (0, {"COM_RCL_EXCEPT": 0, "COM_RC_IN_MODE": 4}, "PX4 1.13"),  # version unknown: 1.13's
])
def test_a_px4_setup_that_turns_offboard_into_the_rc_loss_failsafe_is_refused(
        mission, raw: int, params: dict[str, int], refused: str | None) -> None:
    from autopilot.flight.errors import SetupRefused

    rig = Rig(mission)
    rig.fc_params = params
    _setup_answered(rig)
    rig.version(raw)
    if refused is None:
        rig.state()
        assert rig.phases.phase is Phase.OFFBOARD
        return
    with pytest.raises(SetupRefused, match=rf"^{refused}.*set COM_RCL_EXCEPT=4 \(bit 2 "
                                           rf"Offboard; now 0\)"):
        rig.state()
    assert [c for c, _, _ in rig.sent_commands()] == [INTERVAL, INTERVAL, REQUEST]  # no arm


def test_unreported_setup_parameters_are_asked_again_then_flown(mission) -> None:
    from autopilot.flight.fc_setup import PARAM_REQUESTS, PARAM_WAIT_S

    rig = Rig(mission)
    rig.fc_params = {}  # a firmware without them ignores the request (PX4-PRM-3)
    _setup_answered(rig)
    rig.version(PX4_1_13_3)
    rig.state()
    for _ in range(PARAM_REQUESTS):
        assert rig.phases.phase is Phase.SETUP
        rig.now += PARAM_WAIT_S
        rig.state()
    assert rig.phases.phase is Phase.OFFBOARD
    assert len(rig.param_requests) == 2 * PARAM_REQUESTS
    assert "FC parameters none; not reported: COM_RCL_EXCEPT, COM_RC_IN_MODE" in rig.events


def test_the_setup_parameters_are_not_asked_of_other_firmwares_or_rc_profiles(mission) -> None:
    for autopilot, offboard_mode in ((M.MAV_AUTOPILOT_ARDUPILOTMEGA, True),
                                     (M.MAV_AUTOPILOT_PX4, False)):
        rig = Rig(mission, offboard_mode=offboard_mode)
        rig.fc_params = {"COM_RCL_EXCEPT": 0}
        rig.heartbeat(autopilot=autopilot)
        rig.state()
        rig.ack(INTERVAL)
        rig.ack(INTERVAL)
        rig.version(PX4_1_13_3)
        rig.state()
        assert rig.phases.phase is Phase.OFFBOARD and rig.param_requests == []
