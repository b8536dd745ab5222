"""The SITL's flight controller in the test process: commands, modes, arming, intake.

A :class:`~sitl.flight_controller.core.FlightController` around a real :class:`~sitl.plant.Plant`
talks over real UDP loopback links to a client :class:`~autopilot.wire.endpoint.MavLink` in
the test. The test drives it message by message: the client sends, the controller handles
what arrived (:meth:`FlightController.handle`), the client reads the replies. Lockstep
advances the clock only on answers, so every test is deterministic and fast.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import pytest
from processes import Inbox

from autopilot.vehicle.actuators import to_actuator_set
from autopilot.vehicle.airframe import load_airframe
from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import MavLink, mavlink
from autopilot.wire.protocol import FORCE_ARM_DISARM, PX4_MAIN_OFFBOARD, px4_main_mode
from sitl.flight_controller.core import FlightController
from sitl.flight_controller.identity import COMPONENT_ID, SYSTEM_ID
from sitl.flight_controller.outputs import CUT
from sitl.plant import Plant
from sitl.scenario import InitialState, SimConfig

pytestmark = pytest.mark.process

M = mavlink
WAIT = 5.0  # s, bound of every wall-clock wait for a datagram on loopback
CLIENT_COMPONENT = M.MAV_COMP_ID_ONBOARD_COMPUTER
TRIM = (0.5, 0.5, 0.25, -0.25, 0.0, 0.0)  # a valid normalised command, exact in float32


class Bench(Inbox):
    """A flight controller and the companion-side client link to it."""

    def __init__(self, initial: InitialState | None = None) -> None:
        port = free_udp_port()
        self.client = MavLink(f"udpin:127.0.0.1:{port}", 1, CLIENT_COMPONENT)
        self.link = MavLink(f"udpout:127.0.0.1:{port}", SYSTEM_ID, COMPONENT_ID)
        airframe = load_airframe("default")
        config = SimConfig(initial=initial or InitialState())
        self.fc = FlightController(Plant(airframe, config, seed=0), airframe, self.link)
        self.received: list[Any] = []  # every reply, for checks after the fact
        self._unseen: list[Any] = []  # replies expect() has not returned yet
        self.fc.run(duration=0.0)  # publishes everything at t = 0; the client learns the peer
        self.boot_heartbeat = self.expect("HEARTBEAT")
        self.expect("ATTITUDE")

    def close(self) -> None:
        self.client.close()
        self.link.close()

    def deliver(self, msg: Any) -> None:
        """Send ``msg`` from the client and let the controller handle it."""
        self.client.send(msg)
        arrived = self.link.recv(WAIT)
        assert arrived, f"{msg.get_type()} did not arrive"
        for m in arrived:
            self.fc.handle(m, self.fc.peers[0])

    def take(self, msgs: list[Any]) -> None:
        self.received.extend(msgs)
        self._unseen.extend(msgs)

    def command(self, command: int, *params: float, target: tuple[int, int] = (1, 1)) -> Any:
        p = (list(params) + [0.0] * 7)[:7]
        return self.client.mav.command_long_encode(*target, command, 0, *p)

    def ack(self, command: int, *params: float) -> int:
        """Send a command to the controller; its COMMAND_ACK result."""
        self.deliver(self.command(command, *params))
        return self.expect("COMMAND_ACK", lambda m: m.command == command).result

    def text(self) -> str:
        return self.expect("STATUSTEXT").text

    def actuators(self, controls: tuple[float, ...], stamp_us: int = 0) -> Any:
        return self.client.mav.set_actuator_control_target_encode(
            stamp_us, 0, SYSTEM_ID, COMPONENT_ID, list(controls) + [0.0, 0.0])

    def answer(self, controls: tuple[float, ...]) -> None:
        """One unstamped actuator command: the lockstep tick of the published state."""
        self.deliver(self.actuators(controls))

    def offboard(self) -> int:
        return self.ack(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                        PX4_MAIN_OFFBOARD)


@pytest.fixture
def bench() -> Iterator[Bench]:
    b = Bench()
    yield b
    b.close()


def test_unknown_command_is_unsupported(bench: Bench) -> None:
    assert bench.ack(M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_UNSUPPORTED


def test_commands_for_another_system_or_component_are_not_acked(bench: Bench) -> None:
    for target in ((2, 1), (1, 2)):
        bench.deliver(bench.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=target))
    assert bench.ack(M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_UNSUPPORTED
    acks = [m.command for m in bench.received if m.get_type() == "COMMAND_ACK"]
    assert acks == [M.MAV_CMD_NAV_TAKEOFF]  # the first ACK to arrive answers the last command
    assert not bench.fc.status.armed


def test_message_interval_sets_the_stream_and_the_lockstep_period(bench: Bench) -> None:
    fc = bench.fc
    assert bench.ack(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE,
                     4000) == M.MAV_RESULT_ACCEPTED
    assert bench.ack(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                     4000) == M.MAV_RESULT_ACCEPTED
    bench.answer(CUT)
    assert fc.clock.step == fc.clock.steps(0.004)  # one tick = the new 250 Hz control period
    state = bench.expect("ATTITUDE", lambda m: m.time_boot_ms > 0)
    assert state.time_boot_ms == 4


@pytest.mark.parametrize(("msg_id", "interval_us"), [
    (M.MAVLINK_MSG_ID_GPS_RAW_INT, 4000),  # not a stream of ours
    (M.MAVLINK_MSG_ID_ATTITUDE, -5),  # negative, not -1 (off)
    (M.MAVLINK_MSG_ID_ATTITUDE + 0.5, 4000),  # not a message id
    (M.MAVLINK_MSG_ID_ATTITUDE, math.nan),
])
def test_bad_message_interval_requests_are_denied(bench: Bench, msg_id: float,
                                                  interval_us: float) -> None:
    assert bench.ack(M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_us) == \
        M.MAV_RESULT_DENIED
    assert bench.fc.peers[0].control_period(bench.fc.clock) == bench.fc.clock.steps(0.02)


def test_request_message_follows_its_ack(bench: Bench) -> None:
    assert bench.ack(M.MAV_CMD_REQUEST_MESSAGE,
                     M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == M.MAV_RESULT_ACCEPTED
    version = bench.expect("AUTOPILOT_VERSION")
    assert version.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert bench.ack(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_GPS_RAW_INT) == \
        M.MAV_RESULT_DENIED


def test_offboard_needs_a_fresh_actuator_stream(bench: Bench) -> None:
    assert bench.offboard() == M.MAV_RESULT_DENIED
    assert bench.text() == "Offboard denied: no valid actuator stream"
    bench.answer(CUT)  # valid, ignored while disarmed, and fresh
    assert bench.offboard() == M.MAV_RESULT_ACCEPTED
    assert bench.text() == "Mode OFFBOARD"
    assert px4_main_mode(bench.boot_heartbeat.custom_mode) != PX4_MAIN_OFFBOARD
    heartbeat = bench.expect("HEARTBEAT")  # announced at once, not at the next 1 Hz one
    assert px4_main_mode(heartbeat.custom_mode) == PX4_MAIN_OFFBOARD
    assert bench.fc.counters.ignored == 1


def test_arming_in_offboard_with_a_stale_stream_is_denied_with_the_reason(bench: Bench) -> None:
    fc = bench.fc
    bench.answer(CUT)
    assert bench.offboard() == M.MAV_RESULT_ACCEPTED
    nan = (math.nan,) * 6
    while fc.clock.step <= fc.clock.steps(fc.config.offboard_loss_timeout_s):
        bench.answer(nan)  # rejected, yet each one ticks the clock: the stream goes stale
    assert bench.ack(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_DENIED
    assert bench.expect("STATUSTEXT", lambda m: m.text.startswith("Arming")).text == \
        "Arming denied: no offboard actuator stream"
    assert not fc.status.armed


def test_arming_in_the_air_is_denied_unless_forced() -> None:
    b = Bench(InitialState(position_m=(0.0, 0.0, -5.0)))
    try:
        assert b.ack(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_DENIED
        assert b.text() == "Arming denied: vehicle not landed"
        assert b.ack(M.MAV_CMD_COMPONENT_ARM_DISARM, 1,
                     FORCE_ARM_DISARM) == M.MAV_RESULT_ACCEPTED
        assert b.fc.status.armed
    finally:
        b.close()


def test_armed_in_offboard_valid_commands_drive_the_plant(bench: Bench) -> None:
    fc = bench.fc
    bench.answer(CUT)
    assert bench.offboard() == M.MAV_RESULT_ACCEPTED
    assert bench.ack(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert bench.expect("STATUSTEXT", lambda m: m.text == "Armed")
    bench.answer(TRIM)
    assert fc.outputs.applied == TRIM and fc.counters.obeyed == 1
    bench.deliver(bench.command(M.MAV_CMD_DO_SET_ACTUATOR, *to_actuator_set(CUT), 0))
    assert fc.outputs.applied == CUT and fc.counters.obeyed == 2


def test_a_nan_actuator_command_is_rejected_counted_and_never_applied(bench: Bench) -> None:
    fc = bench.fc
    bench.answer(CUT)
    assert bench.offboard() == M.MAV_RESULT_ACCEPTED
    assert bench.ack(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    bench.answer(TRIM)
    bench.answer((math.nan, 0.4, 0.0, 0.0, 0.0, 0.0))
    assert fc.counters.rejected["non_finite"] == 1 and fc.counters.rejected_total == 1
    assert fc.outputs.applied == TRIM  # the last valid command still drives the plant
    assert fc.lockstep.ticks == 3  # rejected, it still answered its state
    assert "rejected 1 (non_finite 1)" in fc.summary()


def test_wrong_target_and_group_commands_are_rejected_without_a_tick(bench: Bench) -> None:
    fc = bench.fc
    other = bench.client.mav.set_actuator_control_target_encode(0, 0, 2, 1, list(TRIM) + [0, 0])
    bench.deliver(other)
    assert fc.counters.rejected["target"] == 1 and fc.lockstep.ticks == 0
    group = bench.client.mav.set_actuator_control_target_encode(0, 1, 1, 1, list(TRIM) + [0, 0])
    bench.deliver(group)
    assert fc.counters.rejected["group"] == 1 and fc.lockstep.ticks == 1  # it answers


def test_a_stamped_duplicate_answer_is_stale_and_does_not_move_the_clock(bench: Bench) -> None:
    fc = bench.fc
    bench.answer(CUT)
    period = fc.clock.step
    state = bench.expect("ATTITUDE", lambda m: m.time_boot_ms > 0)
    answer = bench.actuators(CUT, stamp_us=state.time_boot_ms * 1000)
    bench.deliver(answer)
    bench.deliver(answer)
    assert fc.clock.step == 2 * period
    assert (fc.lockstep.ticks, fc.lockstep.stale) == (2, 1)


def test_offboard_loss_disarms_after_the_timeout(bench: Bench) -> None:
    fc = bench.fc
    bench.answer(CUT)
    assert bench.offboard() == M.MAV_RESULT_ACCEPTED
    assert bench.ack(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    armed_at = fc.clock.step
    while fc.status.armed:
        bench.answer((math.nan,) * 6)
        assert fc.clock.step <= armed_at + 2 * fc.clock.steps(fc.config.offboard_loss_timeout_s)
    assert fc.counters.failsafes == 1 and fc.status.failsafe_active
    assert bench.expect("STATUSTEXT", lambda m: m.text.startswith("Failsafe")).text == \
        "Failsafe: offboard lost, thrust cut, disarmed"
    bench.answer(TRIM)
    assert not fc.status.failsafe_active  # a valid command clears it


class _SkewedFc(FlightController):
    """Position on its own grid, 3 ms after the attitude and at half its rate."""

    stream_phases_ms = {M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 3.0}
    companion_rates_hz = {**FlightController.companion_rates_hz,
                          M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 25.0}


def test_position_on_its_own_grid_keeps_its_stamps_and_the_attitude_ticks_lockstep() -> None:
    port = free_udp_port()
    client = MavLink(f"udpin:127.0.0.1:{port}", 1, CLIENT_COMPONENT)
    link = MavLink(f"udpout:127.0.0.1:{port}", SYSTEM_ID, COMPONENT_ID)
    airframe = load_airframe("default")
    try:
        fc = _SkewedFc(Plant(airframe, SimConfig(), seed=0), airframe, link)
        fc.run(duration=0.0)
        got: list[Any] = []
        for _ in range(6):  # six lockstep periods of 20 ms
            got += client.recv(WAIT)
            answer = client.mav.set_actuator_control_target_encode(
                0, 0, SYSTEM_ID, COMPONENT_ID, [0.0] * 8)
            client.send(answer)
            for m in link.recv(WAIT):
                fc.handle(m, fc.peers[0])
        got += client.recv(0.2)
        att = sorted({m.time_boot_ms for m in got if m.get_type() == "ATTITUDE"})
        pos = sorted({m.time_boot_ms for m in got if m.get_type() == "LOCAL_POSITION_NED"})
        assert att == [0, 20, 40, 60, 80, 100, 120]  # the attitude grid is the clock
        # the boot publication sends every stream at t = 0; then 25 Hz, 3 ms after the
        # attitude of its period
        assert pos == [0, 3, 43, 83]
        fc.publisher.republish()  # a lockstep re-send repeats the very stamps
        again = client.recv(WAIT)
        assert {m.get_type(): m.time_boot_ms for m in again} == {
            "ATTITUDE": att[-1], "LOCAL_POSITION_NED": pos[-1]}
    finally:
        client.close()
        link.close()


def test_parameters_are_listed_and_set_over_the_link(bench: Bench) -> None:
    bench.deliver(bench.client.mav.param_request_list_encode(SYSTEM_ID, COMPONENT_ID))
    names = {bench.expect("PARAM_VALUE").param_id for _ in range(3)}
    assert names == {"COM_OF_LOSS_T", "COM_OBL_RC_ACT", "SIM_RATE_HZ"}
    bench.deliver(bench.client.mav.param_set_encode(SYSTEM_ID, COMPONENT_ID, b"COM_OF_LOSS_T",
                                                    2.5, M.MAV_PARAM_TYPE_REAL32))
    assert bench.expect("PARAM_VALUE").param_value == 2.5
    assert bench.fc.params["COM_OF_LOSS_T"] == 2.5


def test_a_start_offset_moves_the_vehicle_from_the_initial_pose() -> None:
    config = SimConfig(initial=InitialState(attitude_rad=(0.0, 0.0, math.radians(170.0))))
    moved = config.shifted_start(2.5, -1.0, 40.0)
    assert moved.initial.position_m == (2.5, -1.0, 0.0)
    assert math.degrees(moved.initial.attitude_rad[2]) == pytest.approx(-150.0)  # wrapped
    with pytest.raises(ValueError, match="finite"):
        config.shifted_start(math.nan, 0.0, 0.0)
