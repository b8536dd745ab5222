"""Commands the servos can follow: the low-pass of nu, rate-aware allocation, the tilt-rate
acceptance, and an estimate that holds on the ground and can leak back down."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from processes import ROOT

from autopilot.config import ConfigError, Section
from autopilot.control.adaptive import AdaptiveOptions, AdaptiveTerm
from autopilot.control.allocation import ActuatorBox, SlewLimit, allocate, split
from autopilot.control.filters import LowPass
from autopilot.control.laws import controller_config
from autopilot.control.model import ControlModel
from autopilot.flight.metrics import acceptance_verdict, tilt_rates, tracking_metrics
from autopilot.flight.step import FlightLog
from autopilot.mission.references import Pose, Trajectory, Transition
from autopilot.mission.schema import load_mission
from autopilot.types import ActuatorCommand, ControlOutput, Reference, VehicleState
from autopilot.vehicle.actuators import normalize
from autopilot.vehicle.airframe import load_airframe

AIRFRAME = load_airframe("default")
MODEL = ControlModel(AIRFRAME)
DT = 0.004  # s, the 250 Hz control period


def test_low_pass_is_the_exact_first_order_response_and_zero_passes_through():
    f = LowPass([2.0, 0.0])
    assert f.update(0.0, [0.0, 0.0]) == [0.0, 0.0]  # the first sample initialises
    for k in range(1, 251):
        y = f.update(k * DT, [1.0, 3.0])
    assert y[0] == pytest.approx(1.0 - math.exp(-2.0 * math.pi * 2.0 * 1.0), rel=1e-12)
    assert y[1] == 3.0
    assert f.update(1.0, [5.0, 5.0])[0] == y[0]  # a repeated time stamp holds the output
    f.reset()
    assert f.update(2.0, [7.0, 7.0]) == [7.0, 7.0]


def _slew_steps(cmd: ActuatorCommand, prev: ActuatorCommand) -> list[float]:
    """Change of each tilt [rad] between two commands."""
    return [abs(a - b) for a, b in zip((*cmd.alpha, *cmd.beta), (*prev.alpha, *prev.beta),
                                       strict=True)]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-40.0, 40.0), min_size=6, max_size=6),
       st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_rate_aware_allocation_never_asks_more_than_the_slew_rate(force, torque):
    """From a hover command, any wanted wrench moves each tilt by at most rate x dt."""
    u_hover = MODEL.wrench_to_input([0.0, 0.0, 0.0, 0.0, 0.0, AIRFRAME.weight])
    hover = split(u_hover)
    wanted = MODEL.wrench_to_input([*torque, force[0], force[1], AIRFRAME.weight + force[2]])
    slew = SlewLimit(AIRFRAME)
    slew.record(0.0, hover, tuple(u_hover))
    a = allocate(wanted, MODEL, None, True, slew.box(DT))
    steps = _slew_steps(a.command, hover)
    limits = [AIRFRAME.alpha.rate * DT] * 2 + [AIRFRAME.beta.rate * DT] * 2
    assert all(s <= lim * (1 + 1e-9) for s, lim in zip(steps, limits, strict=True))
    assert ActuatorBox.ranges(AIRFRAME).contains(a.command)


def test_a_slew_limited_step_heads_for_the_torque_instead_of_dropping_it():
    """Reversing a pitch torque takes the lateral tilts several periods: meanwhile the
    allocation steps from the last command toward the wanted torque as far as the rates
    allow, keeping the roll torque that the (fast) thrusts give; falling back to the
    zero-torque hover would drop the roll torque too."""
    w = AIRFRAME.weight
    previous = split(MODEL.wrench_to_input([0.5, -1.0, 0.0, 0.0, 0.0, w]))
    wanted = MODEL.wrench_to_input([0.5, 1.0, 0.0, 0.0, 0.0, w])
    slew = SlewLimit(AIRFRAME)
    slew.record(0.0, previous, tuple(MODEL.wrench_to_input([0.5, -1.0, 0.0, 0.0, 0.0, w])))
    a = allocate(wanted, MODEL, None, True, slew.box(DT))
    assert a.saturated
    roll, pitch = MODEL.input_to_wrench(list(a.u))[:2]
    assert roll == pytest.approx(0.5, rel=1e-6)
    assert -1.0 < pitch < 1.0
    assert max(_slew_steps(a.command, previous)[2:]) == pytest.approx(AIRFRAME.beta.rate * DT,
                                                                       rel=1e-2)  # bisection


def test_without_a_previous_command_the_box_is_the_ranges():
    slew = SlewLimit(AIRFRAME)
    assert slew.box(1.0) == ActuatorBox.ranges(AIRFRAME)
    slew.record(1.0, ActuatorCommand((30.0, 30.0), (0.0, 0.0), (0.0, 0.0)), (0.0,) * 6)
    assert slew.box(1.0) == ActuatorBox.ranges(AIRFRAME)  # no time has passed: no limit
    assert slew.box(1.004) != ActuatorBox.ranges(AIRFRAME)
    assert SlewLimit(AIRFRAME, enabled=False).box(2.0) == ActuatorBox.ranges(AIRFRAME)


def test_the_filter_and_rate_limits_are_configured_and_validated():
    default = controller_config(Section({}, "m.yaml", "controller"))
    assert default.accel_filter_hz == (20.0, 10.0, 20.0, 4.0, 4.0, 4.0)
    assert not default.rate_limits
    thesis = controller_config(Section({"accel_filter_hz": 0, "rate_limits": True},
                                       "m.yaml", "controller"))
    assert thesis.accel_filter_hz == (0.0,) * 6 and thesis.rate_limits
    with pytest.raises(ConfigError, match="controller.accel_filter_hz"):
        controller_config(Section({"accel_filter_hz": 200, "rate_hz": 250}, "m.yaml",
                                  "controller"))  # above the 125 Hz Nyquist rate


def _flight_log(controls: list[tuple[float, ...]]) -> FlightLog:
    log = FlightLog()
    state = VehicleState(0.0, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                         (0.0, 0.0, 0.0))
    cmd = ActuatorCommand((30.0, 30.0), (0.0, 0.0), (0.0, 0.0))
    for k, c in enumerate(controls):
        out = ControlOutput(cmd, (0.0,) * 6, (0.0,) * 6, 0.0, (), False)
        log.record(k * DT, state, Reference(), out, c, 1.0)
    return log


def test_a_chattering_tilt_fails_the_acceptance_and_a_smooth_one_passes():
    mission = load_mission(ROOT / "mission_files" / "pitch_hover_30.yaml")
    t_end = mission.duration
    n = int(t_end / DT)
    hover = 0.5
    smooth = [(hover, hover, 0.0, 0.0, 0.1 * math.sin(k * DT), 0.0) for k in range(n)]
    chatter = [(hover, hover, 0.0, 0.0, 0.05 * (-1) ** k, 0.0) for k in range(n)]
    ok = tracking_metrics(mission, _flight_log(smooth))
    bad = tracking_metrics(mission, _flight_log(chatter))
    assert ok["tilt_rate_rms_share"] < 0.25 and acceptance_verdict(mission, ok)[0]
    # +-3 deg every 4 ms is 1500 deg/s against a 300 deg/s servo
    assert bad["tilt_rate_p99_deg_s"]["beta1"] == pytest.approx(1500.0, rel=1e-6)
    passed, failures = acceptance_verdict(mission, bad)
    assert not passed and any("tilt_rate_p99_share" in f for f in failures)


def test_tilt_rates_are_degrees_per_second_of_the_physical_tilt():
    c0 = normalize(ActuatorCommand((30.0, 30.0), (0.0, 0.0), (0.0, 0.0)), AIRFRAME)
    c1 = normalize(ActuatorCommand((30.0, 30.0), (math.radians(1.0), 0.0),
                                   (0.0, math.radians(-2.0))), AIRFRAME)
    r = tilt_rates(np.array([c0, c1]), np.array([0.0, 0.01]), AIRFRAME)
    assert r[0] == pytest.approx([100.0, 0.0, 0.0, -200.0])


def test_the_trajectory_marks_references_at_the_ground():
    ground = Pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    up = Pose((0.0, 0.0, -2.0), (0.0, 0.0, 0.0))
    traj = Trajectory([Transition(ground, up, 4.0)], ground_down_m=0.0)
    assert traj.update(0.0).near_ground and not traj.update(3.0).near_ground
    assert not Trajectory([Transition(ground, up, 4.0)]).update(0.0).near_ground


def _term(**options: object) -> AdaptiveTerm:
    return AdaptiveTerm(MODEL, AdaptiveOptions(gamma=1.0, delta0=1.0, delta_decay=0.0,
                                               **options))  # type: ignore[arg-type]


def _run(term: AdaptiveTerm, q_err: list[float], t0: float, seconds: float,
         on_ground: bool = False) -> float:
    q = [0.0] * 6
    for k in range(int(seconds / DT)):
        t = t0 + k * DT
        term.u2(t, q_err, q, 0)
        term.adapt(t, q_err, q, False, on_ground)
    return term.estimate()[0]


def test_adaptation_holds_on_the_ground():
    term = _term()
    assert _run(term, [0.1] * 6, 0.0, 2.0, on_ground=True) == 0.0
    assert _run(term, [0.1] * 6, 2.0, 2.0) == pytest.approx(0.2, rel=0.01)


def test_sigma_leakage_settles_at_the_error_over_sigma_and_falls_when_it_is_gone():
    term = _term(leakage="sigma", leakage_gain=(0.5,) * 6)
    up = _run(term, [0.2] * 6, 0.0, 40.0)
    assert up == pytest.approx(0.2 / 0.5, rel=1e-3)  # mean |Q| = sigma rho
    down = _run(term, [0.0] * 6, 40.0, 4.0)
    assert down == pytest.approx(up * math.exp(-1.0 * 0.5 * 4.0), rel=0.01)  # rate gamma sigma
    plain = _term()
    assert _run(plain, [0.2] * 6, 0.0, 40.0) == pytest.approx(8.0, rel=1e-3)  # only grows


def test_e_modification_is_held_below_one_over_nu_and_still_at_zero_error():
    term = _term(leakage="e", leakage_gain=(2.0,) * 6)
    up = _run(term, [1.0] * 6, 0.0, 20.0)
    assert up == pytest.approx(0.5, rel=1e-3)
    assert _run(term, [0.0] * 6, 20.0, 5.0) == up
