"""The state predictor moves (q, q') forward by the measured age on the control model.

Against the model's own forward dynamics: a state at hover trim stays where it is, a rate moves
its angle by rate x tau, an input away from trim accelerates the state as
ControlModel.accelerations says, the masked channels keep their measured values and the age is
clamped. The closed-loop benefit is a campaign figure (docs/control.md, latency margin).
"""

from __future__ import annotations

import math

import pytest

from autopilot.control.model import ControlModel
from autopilot.control.prediction import MAX_TAU_S, StatePredictor
from autopilot.vehicle.airframe import load_airframe

MODEL = ControlModel(load_airframe("default"))
Q0 = [0.0, -math.radians(30.0), 0.0, 1.0, -2.0, 3.0]  # thesis frame: 30 deg nose-up
HOLD_S = 0.002


def _trim_u() -> list[float]:
    return MODEL.virtual_input(Q0, [0.0] * 6, [0.0] * 6)


def test_a_state_at_hover_trim_stays_and_a_rate_moves_its_angle():
    p = StatePredictor(MODEL, HOLD_S)
    p.record(0.0, _trim_u())
    q, qdot = p.predict(Q0, [0.0] * 6, 0.008)
    assert q == pytest.approx(Q0, abs=1e-12) and qdot == pytest.approx([0.0] * 6, abs=1e-9)
    rates = [0.5, 0.0, -0.2, 0.1, 0.0, 0.0]
    q, _ = p.predict(Q0, rates, 0.008)
    tau = 0.008 + HOLD_S
    assert q[0] - Q0[0] == pytest.approx(0.5 * tau, rel=1e-3)
    assert q[3] - Q0[3] == pytest.approx(0.1 * tau, rel=1e-3)


def test_an_input_off_trim_accelerates_the_state_as_the_model_says():
    p = StatePredictor(MODEL, 0.0)
    u = [x + d for x, d in zip(_trim_u(), [2.0, 2.0, 1.0, -1.0, 0.5, 0.5], strict=True)]
    p.record(0.0, u)
    acc = MODEL.accelerations(Q0, [0.0] * 6, u)
    q, qdot = p.predict(Q0, [0.0] * 6, 0.01)
    assert qdot == pytest.approx([a * 0.01 for a in acc], rel=1e-9)
    assert q == pytest.approx([x + 0.5 * a * 1e-4 for x, a in zip(Q0, acc, strict=True)],
                              rel=1e-9)
    d_hat = [0.0, 1.0, 0.0, 0.0, 0.0, -0.5]  # the steady-disturbance estimate adds to it
    _, qdot = p.predict(Q0, [0.0] * 6, 0.01, d_hat)
    assert qdot[1] == pytest.approx((acc[1] + 1.0) * 0.01) and \
        qdot[5] == pytest.approx((acc[5] - 0.5) * 0.01)


def test_the_actuators_reach_a_new_command_through_their_lag():
    p = StatePredictor(MODEL, 0.0)
    trim = _trim_u()
    p.record(0.0, trim)
    step = [trim[0] + 4.0, *trim[1:]]
    p.record(0.004, step)  # one period of a 30 ms tilt lag: 1 - e^(-4/30) of the step
    acc = MODEL.accelerations(Q0, [0.0] * 6, p._u_act)
    lag = MODEL.airframe.alpha.time_constant
    assert p._u_act[0] - trim[0] == pytest.approx(4.0 * (1.0 - math.exp(-0.004 / lag)))
    assert acc != MODEL.accelerations(Q0, [0.0] * 6, step)


def test_masked_channels_keep_the_measurement_and_the_age_is_clamped():
    p = StatePredictor(MODEL, HOLD_S, channels=(True, False, True, True, True, True))
    p.record(0.0, _trim_u())
    rates = [0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
    q, qdot = p.predict(Q0, rates, 0.008)
    assert q[1] == Q0[1] and qdot[1] == 0.3
    assert q[0] != Q0[0]
    acc = MODEL.accelerations(Q0, rates, _trim_u())[0]
    q, _ = p.predict(Q0, rates, 10.0)  # a stale state is not a latency to undo
    tau = MAX_TAU_S
    assert q[0] - Q0[0] == pytest.approx(0.3 * tau + 0.5 * acc * tau * tau, rel=1e-9)
    q, _ = p.predict(Q0, rates, -1.0)  # a negative age (clock skew) predicts the hold only
    tau = HOLD_S
    assert q[0] - Q0[0] == pytest.approx(0.3 * tau + 0.5 * acc * tau * tau, rel=1e-9)


def test_before_any_command_the_state_passes_unchanged():
    p = StatePredictor(MODEL, HOLD_S)
    assert p.predict(Q0, [1.0] * 6, 0.01) == (Q0, [1.0] * 6)
