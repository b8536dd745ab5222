"""Latency as a real flight controller shows it, end to end over real UDP.

The SITL's state stamps are the sample's time (PX4, the ideal core) or the send time
(ArduPilot), docs/firmware/px4.md PX4-ST-1, PX4-ST-2, PX4-ST-3 and ardupilot.md AP-ST-1,
AP-ST-2; every personality answers TIMESYNC as its firmware does and sends its own requests
(PX4-TS-1, PX4-TS-2, PX4-TS-3; AP-TS-1, AP-TS-2, AP-TS-3, AP-TS-4):
a flight controller in this process on loopback links, driven message by message in lockstep.
Then the autopilot's measured age of each state (``VehicleState.age_s``) in ``dualduct sim``
flights, lockstep and real time, and the in-process engine's, which is the lockstep flight's.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from processes import Inbox, dualduct, short_mission

from autopilot.mission.schema import load_mission
from autopilot.vehicle.airframe import load_airframe
from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import MavLink, mavlink
from harness.inprocess import fly_in_process
from sitl.flight_controller.ardupilot import ArduCopter
from sitl.flight_controller.core import FlightController
from sitl.flight_controller.identity import COMPONENT_ID, SYSTEM_ID
from sitl.flight_controller.px4 import Px4v113, Px4v114
from sitl.plant import Plant
from sitl.scenario import SensorConfig, SimConfig

pytestmark = pytest.mark.process

M = mavlink
PERIOD_US = 4000  # the control period the benches stream the state at
FIRMWARES = {"ideal": FlightController, "px4-1.13": Px4v113, "px4-1.14": Px4v114,
             "ardupilot-copter": ArduCopter}
SAMPLE_STAMPED = ("ideal", "px4-1.13", "px4-1.14")  # PX4-ST-1; ArduPilot: AP-ST-1


class Bench(Inbox):
    """A flight controller of one personality and the companion's link to it, in lockstep."""

    def __init__(self, firmware: str, latency_s: float = 0.0, gcs: bool = False) -> None:
        port, gcs_port = free_udp_port(), free_udp_port()
        self.client = MavLink(f"udpin:127.0.0.1:{port}", 1, M.MAV_COMP_ID_ONBOARD_COMPUTER)
        self.link = MavLink(f"udpout:127.0.0.1:{port}", SYSTEM_ID, COMPONENT_ID)
        self.gcs = MavLink(f"udpin:127.0.0.1:{gcs_port}", 255, 190) if gcs else None
        self.gcs_link = MavLink(f"udpout:127.0.0.1:{gcs_port}", SYSTEM_ID, COMPONENT_ID) \
            if gcs else None
        airframe = load_airframe("default")
        plant = Plant(airframe, SimConfig(sensors=SensorConfig(latency_s=latency_s)), seed=0)
        self.fc = FIRMWARES[firmware](plant, airframe, self.link,
                                      [self.gcs_link] if self.gcs_link else [])
        self.received: list[Any] = []
        self._unseen: list[Any] = []
        self.fc.run(duration=0.0)  # the boot publication; the client learns the peer
        self.expect("HEARTBEAT")

    def close(self) -> None:
        for link in (self.client, self.link, self.gcs, self.gcs_link):
            if link is not None:
                link.close()

    def take(self, msgs: list[Any]) -> None:
        self.received.extend(msgs)
        super().take(msgs)

    def deliver(self, msg: Any) -> None:
        """Send ``msg`` from the companion and let the flight controller handle it."""
        self.client.send(msg)
        arrived = self.link.recv(self.wait_s)
        assert arrived, f"{msg.get_type()} did not arrive"
        for m in arrived:
            self.fc.handle(m, self.fc.peers[0])

    def interval(self, msg_id: int, interval_us: int) -> int:
        self.deliver(self.client.mav.command_long_encode(
            SYSTEM_ID, COMPONENT_ID, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, interval_us,
            0, 0, 0, 0, 0))
        return self.expect("COMMAND_ACK",
                           lambda m: m.command == M.MAV_CMD_SET_MESSAGE_INTERVAL).result

    def start(self) -> None:
        """The boot publication again with the streams asked for (the SITL's boot re-send:
        ArduPilot streams nothing until asked, so only this starts the lockstep clock)."""
        self.fc.boot_resend()

    def answer(self) -> None:
        """One unstamped actuator command: the lockstep tick of the published state."""
        self.deliver(self.client.mav.set_actuator_control_target_encode(
            0, 0, SYSTEM_ID, COMPONENT_ID, [0.0] * 8))

    def settle(self) -> None:
        """Take whatever is still on its way."""
        self.take(self.client.recv(0.2))

    def of_type(self, mtype: str) -> list[Any]:
        return [m for m in self.received if m.get_type() == mtype]


@pytest.fixture
def bench() -> Any:
    made: list[Bench] = []

    def make(*args: Any, **kwargs: Any) -> Bench:
        made.append(Bench(*args, **kwargs))
        return made[-1]

    yield make
    for b in made:
        b.close()


# -- the SITL's stamps ------------------------------------------------------------------------

@pytest.mark.parametrize("firmware", list(FIRMWARES))
@pytest.mark.parametrize("latency_s", [0.0, 0.008])
def test_attitude_stamps_are_the_sample_time_behind_the_publication(
        bench: Any, firmware: str, latency_s: float) -> None:
    """Each ATTITUDE against the SERVO_OUTPUT_RAW of its datagram (publication-stamped on
    every firmware): 8 ms behind on PX4 and the ideal core with an 8 ms sensor latency, level
    on ArduPilot (stamped when sent) and without latency; no sample twice (PX4-ST-3)."""
    b = bench(firmware, latency_s)
    for mid in (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW):
        assert b.interval(mid, PERIOD_US) == M.MAV_RESULT_ACCEPTED
    b.start()
    for _ in range(40):
        b.answer()
    b.settle()
    pairs, attitude = [], None
    for m in b.received:
        if m.get_type() == "ATTITUDE":
            attitude = m
        elif m.get_type() == "SERVO_OUTPUT_RAW" and attitude is not None:
            pairs.append((attitude.time_boot_ms, m.time_usec // 1000))
            attitude = None
    assert len(pairs) >= 35
    behind = latency_s * 1000 if firmware in SAMPLE_STAMPED else 0.0
    assert {pub - ms for ms, pub in pairs[5:]} == {behind}
    stamps = [ms for ms, _ in pairs[1:]]  # after the boot publication and its re-send
    assert stamps == sorted(set(stamps))  # never the same sample again
    assert {b - a for a, b in zip(stamps[5:], stamps[6:], strict=False)} == {4}


def test_a_slot_whose_sample_went_out_already_sends_no_state_and_the_clock_runs_on(
        bench: Any) -> None:
    """8 ms of latency at a 4 ms period: the first answer draws the state of 12 ms, which
    carries the sample of 4 ms; the slots of 4 and 8 ms had only the boot sample to send."""
    b = bench("ideal", 0.008)
    assert b.interval(M.MAVLINK_MSG_ID_ATTITUDE, PERIOD_US) == M.MAV_RESULT_ACCEPTED
    b.answer()
    assert b.fc.clock.time_usec == 12_000
    b.answer()
    b.settle()
    assert [m.time_boot_ms for m in b.of_type("ATTITUDE")] == [0, 4, 8]
    assert b.fc.lockstep.ticks == 2 and b.fc.lockstep.stale == 0


# -- TIMESYNC -----------------------------------------------------------------------------------

@pytest.mark.parametrize("firmware", list(FIRMWARES))
def test_timesync_requests_are_answered_with_the_boot_clock_and_answers_never(
        bench: Any, firmware: str) -> None:
    b = bench(firmware)
    assert b.interval(M.MAVLINK_MSG_ID_ATTITUDE, PERIOD_US) == M.MAV_RESULT_ACCEPTED
    b.start()
    for _ in range(5):
        b.answer()
    ts1 = 123_456_789_012
    b.deliver(M.MAVLink_timesync_message(0, ts1))
    reply = b.expect("TIMESYNC", lambda m: m.tc1 != 0)
    assert (reply.tc1, reply.ts1) == (b.fc.clock.time_usec * 1000, ts1) == (20_000_000, ts1)
    b.deliver(M.MAVLink_timesync_message(77, ts1 + 1))  # an answer: PX4-TS-2, AP-TS-2
    b.settle()
    assert not [m for m in b.of_type("TIMESYNC") if m.ts1 == ts1 + 1]
    assert b.fc.commands.timesync_answers == 1


@pytest.mark.parametrize("firmware", ["ideal", "px4-1.14"])
def test_px4_streams_its_own_requests_at_10_hz_on_the_onboard_link_only(
        bench: Any, firmware: str) -> None:
    b = bench(firmware, gcs=True)
    assert b.interval(M.MAVLINK_MSG_ID_ATTITUDE, PERIOD_US) == M.MAV_RESULT_ACCEPTED
    for _ in range(55):  # 220 ms
        b.answer()
    b.settle()
    requests = [m for m in b.of_type("TIMESYNC") if m.tc1 == 0]
    assert [m.ts1 for m in requests] == [0, 100_000_000, 200_000_000]  # PX4-TS-3: boot, ns
    assert b.gcs is not None
    assert not [m for m in b.gcs.recv(0.5) if m.get_type() == "TIMESYNC"]  # NORMAL mode


def test_ardupilot_sends_its_own_request_every_10_s_on_every_link_and_it_is_no_stream(
        bench: Any) -> None:
    b = bench("ardupilot-copter", gcs=True)
    assert b.interval(M.MAVLINK_MSG_ID_TIMESYNC, 100_000) == M.MAV_RESULT_DENIED
    b.deliver(b.client.mav.command_long_encode(
        SYSTEM_ID, COMPONENT_ID, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_TIMESYNC,
        0, 0, 0, 0, 0, 0))
    assert b.expect("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_REQUEST_MESSAGE).result \
        == M.MAV_RESULT_DENIED
    b.settle()
    assert not b.of_type("TIMESYNC")  # not at boot either
    b.fc._advance(b.fc.clock.steps(10.001))  # AP-TS-3: more than 10000 ms after boot
    b.settle()
    assert [(m.tc1, m.ts1) for m in b.of_type("TIMESYNC")] == [(0, 10_001_000_000 + 1)]
    assert b.gcs is not None  # AP-TS-4: ns plus the system id, on the GCS link too
    assert [(m.tc1, m.ts1) for m in b.gcs.recv(1.0) if m.get_type() == "TIMESYNC"] == \
        [(0, 10_001_000_001)]


# -- the autopilot's measured age ------------------------------------------------------------

def _mission(tmp: Path, latency_s: float) -> Path:
    path = short_mission(tmp)
    data = yaml.safe_load(path.read_text())
    data["sim"]["sensors"]["latency_s"] = latency_s
    out = tmp / f"short_latency_{latency_s:g}.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def _sim(tmp: Path, mission: Path, *extra: str) -> dict[str, Any]:
    folder = tmp / ("run" + "".join(extra).replace("-", "_"))
    r = dualduct("sim", str(mission), "--log", str(folder), "--json", "--no-report", *extra,
                 timeout=180)
    assert r.returncode in (0, 1), r.stderr[-2000:]
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["completed"], summary["reason"]
    return summary


@pytest.mark.parametrize("latency_s", [0.0, 0.008])
def test_the_autopilot_measures_the_sensor_latency_as_the_state_age(
        tmp_path: Path, latency_s: float) -> None:
    """Lockstep: exactly the latency (the servo feedback of each state's datagram is the FC's
    clock at reception); real time: the latency plus the link, within a control period,
    on a clock synced by TIMESYNC round trips."""
    mission = _mission(tmp_path, latency_s)
    lockstep = _sim(tmp_path, mission)
    m = lockstep["metrics"]
    assert m["state_age_median_ms"] == m["state_age_max_ms"] == latency_s * 1000
    assert lockstep["timesync"]["requests"] == 0  # no round trips against lockstep
    realtime = _sim(tmp_path, mission, "--realtime")
    m = realtime["metrics"]
    assert latency_s * 1000 <= m["state_age_median_ms"] < latency_s * 1000 + 4.0, m
    ts = realtime["timesync"]
    assert ts["requests"] > 50 and ts["samples"] > 25, ts  # 10 Hz for ~10 s


def test_the_in_process_engine_gives_the_lockstep_flights_ages(tmp_path: Path) -> None:
    mission_file = _mission(tmp_path, 0.008)
    wire = _sim(tmp_path, mission_file, "--firmware", "ideal")["metrics"]
    mission = load_mission(mission_file)
    local = fly_in_process(mission, Plant(mission.airframe, SimConfig.from_mission(mission_file)))
    assert local.metrics["state_age_median_ms"] == 8.0
    assert {k: v for k, v in local.metrics.items() if k in wire} == \
        {k: v for k, v in wire.items() if k in local.metrics}
