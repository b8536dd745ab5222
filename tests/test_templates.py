"""The templates a new law and a new flight-controller personality start from: they import,
implement their interfaces, and work (the law flies, the personality answers)."""

from __future__ import annotations

import math
import random
from collections.abc import Iterator
from typing import Any

import pytest
import yaml
from processes import ROOT, Inbox

from autopilot.control.base import TrackingController
from autopilot.control.law_template import TemplateLaw
from autopilot.control.model import ControlModel
from autopilot.control.nominal import NominalTerm
from autopilot.mission.schema import mission_from_dict
from autopilot.types import Reference, VehicleState
from autopilot.vehicle.airframe import load_airframe
from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import MavLink, mavlink
from harness.inprocess import fly_in_process
from sitl.flight_controller.core import FlightController
from sitl.flight_controller.personality_template import Personality, TemplatePersonality
from sitl.plant import Plant
from sitl.scenario import SimConfig

M = mavlink
L1 = (18.3, 6.1, 18.3, 3.9, 3.9, 3.9)  # 1/s, pitch_hover_30's
L2 = (8.3, 2.76, 8.3, 4.7, 4.7, 4.7)  # 1/s
FILTER = (20.0, 3.0, 20.0, 4.0, 4.0, 4.0)  # Hz


@pytest.mark.unit
def test_the_template_law_holds_a_level_hover_with_the_weight() -> None:
    airframe = load_airframe("default")
    law = TemplateLaw(ControlModel(airframe), L1, L2)
    hover = VehicleState(0.0, (0.0, 0.0, -2.0), (0.0,) * 3, (0.0,) * 3, (0.0,) * 3)
    out = law.update(0.0, hover, Reference(position=(0.0, 0.0, -2.0)))
    assert sum(out.command.thrust) == pytest.approx(airframe.weight, rel=1e-9)  # N
    assert out.error == (0.0,) * 6 and out.q_norm == 0.0 and not out.saturated
    low = VehicleState(0.0, (0.0, 0.0, -1.5), (0.0,) * 3, (0.0,) * 3, (0.0,) * 3)
    law.reset()
    assert sum(law.update(0.0, low, Reference(position=(0.0, 0.0, -2.0))).command.thrust) > \
        airframe.weight  # 0.5 m low (NED down +): more thrust


@pytest.mark.unit
def test_the_template_law_is_the_nominal_thesis_law_step_for_step() -> None:
    model = ControlModel(load_airframe("default"))
    template = TemplateLaw(model, L1, L2, FILTER)
    nominal = TrackingController("nominal", model, list(L1), list(L2),
                                 NominalTerm(), accel_filter_hz=list(FILTER))
    rng = random.Random(3)
    for k in range(50):
        t = k * 0.004  # s, 250 Hz
        state = VehicleState(t, (rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), -2.0),
                             (rng.uniform(-0.2, 0.2),) * 3, (rng.uniform(-0.1, 0.1),) * 3,
                             (rng.uniform(-0.3, 0.3),) * 3)
        ref = Reference(position=(0.0, 0.0, -2.0), attitude=(0.0, math.radians(10.0), 0.0))
        a, b = template.update(t, state, ref), nominal.update(t, state, ref)
        assert a.command == b.command and a.error == b.error and a.q_norm == b.q_norm


@pytest.mark.unit
def test_the_template_law_flies_a_short_pitched_hover_within_the_acceptance() -> None:
    data = yaml.safe_load((ROOT / "mission_files" / "pitch_hover_30.yaml").read_text())
    data["segments"] = [
        {"takeoff": {"altitude_m": 1.0, "duration_s": 2.0}},
        {"hold": {"position_m": [0.0, 0.0, -1.0], "attitude_deg": [0.0, 10.0, 0.0],
                  "transition_s": 1.5, "duration_s": 4.0}},
        {"land": {"duration_s": 3.0, "level_s": 1.0}}]
    mission = mission_from_dict(data, "short_hover.yaml")
    c = mission.controller
    law = TemplateLaw(ControlModel(mission.airframe), c.l1, c.l2, c.accel_filter_hz)
    plant = Plant(mission.airframe, SimConfig.from_dict(data["sim"], data["initial"]))
    result = fly_in_process(mission, plant, controller=law)
    assert result.completed and result.passed, result.failures
    assert 0.0 < result.metrics["rms_position_m"] <= mission.acceptance.rms_position_m
    assert result.metrics["samples"] > 500


class _Bench(Inbox):
    """The template personality on a loopback link, and the companion's end of it."""

    def __init__(self) -> None:
        port = free_udp_port()
        self.client = MavLink(f"udpin:127.0.0.1:{port}", 1, M.MAV_COMP_ID_ONBOARD_COMPUTER)
        self.link = MavLink(f"udpout:127.0.0.1:{port}", 1, 1)
        airframe = load_airframe("default")
        self.fc = TemplatePersonality(Plant(airframe, SimConfig(), seed=0), airframe, self.link)
        self._unseen: list[Any] = []
        self.fc.run(duration=0.0)  # the t = 0 publication: the client learns the peer

    def ack(self, command: int, *params: float) -> int:
        msg = self.client.mav.command_long_encode(1, 1, command, 0,
                                                  *(list(params) + [0.0] * 7)[:7])
        self.client.send(msg)
        for m in self.link.recv(self.wait_s):
            self.fc.handle(m, self.fc.peers[0])
        return self.expect("COMMAND_ACK", lambda a: a.command == command).result


@pytest.fixture
def bench() -> Iterator[_Bench]:
    b = _Bench()
    yield b
    b.client.close()
    b.link.close()


@pytest.mark.process
def test_the_template_personality_speaks_its_seams(bench: _Bench) -> None:
    assert isinstance(bench.fc, Personality)
    assert bench.expect("HEARTBEAT").autopilot == M.MAV_AUTOPILOT_GENERIC
    interval = M.MAV_CMD_SET_MESSAGE_INTERVAL
    assert bench.ack(interval, M.MAVLINK_MSG_ID_ATTITUDE, 1000.0) == M.MAV_RESULT_DENIED  # us
    assert bench.ack(interval, M.MAVLINK_MSG_ID_ATTITUDE, 4000.0) == M.MAV_RESULT_ACCEPTED
    assert bench.fc.params["ARM_MAX_TILT"] == bench.fc.config.max_arm_tilt_deg


@pytest.mark.unit
def test_every_shipped_personality_has_the_seams_the_protocol_names() -> None:
    from sitl.flight_controller.personalities import FIRMWARES, firmware_class

    seams = [n for n in (*Personality.__annotations__, *vars(Personality))
             if not n.startswith("_")]
    assert {"name", "companion_rates_hz", "parameters", "handle"} <= set(seams)
    for cls in (*(firmware_class(name) for name in FIRMWARES), TemplatePersonality):
        assert issubclass(cls, FlightController)
        assert [s for s in seams if not hasattr(cls, s)] == [], cls
