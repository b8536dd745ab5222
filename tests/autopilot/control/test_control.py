"""Control laws behind the common interface: wrapping, configuration, adaptive behaviour."""

import math
from dataclasses import replace

import pytest

from autopilot.config import ConfigError, Section
from autopilot.control.laws import controller_config, make_controller
from autopilot.control.model import ControlModel
from autopilot.control.robust import robust_gain
from autopilot.types import Reference, VehicleState
from autopilot.vehicle.airframe import load_airframe


@pytest.fixture(scope="module")
def model():
    return ControlModel(load_airframe("default"))


def hover_state(yaw=0.0, t=0.0):
    return VehicleState(t, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), (0.0, 0.0, yaw), (0.0, 0.0, 0.0))


@pytest.mark.parametrize("law", ["nominal", "robust", "adaptive", "pid"])
def test_yaw_error_across_180_takes_the_short_way(model, law):
    c = make_controller(controller_config(Section({"law": law}, "m")), model)
    # at +179 deg, asked for -179 deg: the short way is +2 deg, i.e. yaw right (clockwise),
    # a positive FRD yaw torque, which is a negative thesis tau_z
    out = c.update(0.0, hover_state(math.radians(179)), Reference(
        position=(0.0, 0.0, -2.0), attitude=(0.0, 0.0, math.radians(-179))))
    assert abs(out.error[2]) == pytest.approx(math.radians(2), abs=1e-9)
    tau_z = model.input_to_wrench(list(out.u))[2]
    assert tau_z < 0


def test_every_law_holds_level_hover_with_trim(model):
    for law in ("nominal", "robust", "adaptive", "pid"):
        c = make_controller(controller_config(Section({"law": law}, "m")), model)
        out = c.update(0.0, hover_state(), Reference(position=(0.0, 0.0, -2.0)))
        assert out.command.thrust == pytest.approx((31.85, 31.85))
        assert not out.saturated


def test_adaptive_estimates_grow_with_error_and_freeze_when_saturated(model):
    cfg = {"law": "adaptive", "adaptive": {"gamma": 2.0, "delta_floor": 0.02,
                                           "rho_max": [3, 3, 3, 2, 2, 2],
                                           "freeze_on_saturation": True}}
    c = make_controller(controller_config(Section(cfg, "m")), model)
    ref = Reference(position=(0.1, 0.0, -2.0))
    for k in range(100):
        out = c.update(k * 0.004, hover_state(t=k * 0.004), ref)
    assert out.rho_hat[3] > 0.0 and out.rho_hat[4] == 0.0  # only the north channel has error
    assert out.rho_hat[3] <= 2.0
    big = Reference(position=(0.0, 0.0, -40.0))  # 38 m climb demand: saturates
    before = c.update(1.0, hover_state(t=1.0), big).rho_hat
    after = c.update(1.004, hover_state(t=1.004), big)
    assert after.saturated and after.rho_hat == before


def test_robust_gain_gives_the_requested_bound():
    eps = robust_gain(rho=10.0, ultimate_bound=0.5, l2_min=4.0)
    assert 10.0 / (2 * math.sqrt(4.0 * eps)) == pytest.approx(0.5)


def test_bad_controller_config_names_field():
    with pytest.raises(ConfigError, match="controller.L1"):
        controller_config(Section({"L1": [1, 2]}, "m.yaml", "controller"))
    with pytest.raises(ConfigError, match="controller.law"):
        controller_config(Section({"law": "lqr"}, "m.yaml", "controller"))
    with pytest.raises(ConfigError, match="controller.adaptive.gama"):
        controller_config(Section({"adaptive": {"gama": 1}}, "m.yaml", "controller"))


def _adaptive_term(model, **adaptive):
    from autopilot.control.adaptive import AdaptiveTerm
    cfg = controller_config(Section({"adaptive": adaptive}, "m.yaml", "controller"))
    return AdaptiveTerm(model, cfg.adaptive)


def test_max_gain_caps_the_small_signal_gain_of_u2(model):
    q = [0.0] * 6
    term = _adaptive_term(model, delta0=0.001, delta_decay_per_s=0.0, rho0=2.0,
                          max_gain_per_s=[10, 20, 30, 40, 50, 60])
    small = [1e-6] * 6
    u2 = term.u2(0.0, small, q, 0)
    for j, cap in enumerate((10, 20, 30, 40, 50, 60)):
        assert -u2[j] / small[j] == pytest.approx(cap, rel=1e-3)
    big = [100.0] * 6  # far outside the boundary layer u2 still tends to -rho sign(Q) (4.51)
    assert all(-x == pytest.approx(2.0, rel=0.01) for x in term.u2(0.0, big, q, 0))
    plain = _adaptive_term(model, delta0=0.001, delta_decay_per_s=0.0, rho0=2.0)
    assert -plain.u2(0.0, small, q, 0)[0] / small[0] == pytest.approx(4.0 / 0.001, rel=1e-2)


def test_q_filter_low_passes_q_for_u2_and_adaptation(model):
    q = [0.0] * 6
    w = 2.0
    term = _adaptive_term(model, gamma=1.0, delta0=1.0, delta_decay_per_s=0.0, rho0=1.0,
                          q_filter_rad_s=[w, w, w, w, w, 0.0])
    plain = _adaptive_term(model, gamma=1.0, delta0=1.0, delta_decay_per_s=0.0, rho0=1.0)
    dt = 0.004
    for a in (term, plain):  # the filter starts at the first Q seen
        a.u2(0.0, [0.0] * 6, q, 0)
        a.adapt(0.0, [0.0] * 6, q, False)
    step = [0.1] * 6
    for k in range(1, 126):  # 0.5 s of a step in Q
        t = k * dt
        rho = term.estimate()  # the estimate u2 uses this step
        u2 = term.u2(t, step, q, 0)
        term.adapt(t, step, q, False)
        plain.u2(t, step, q, 0)
        plain.adapt(t, step, q, False)
    qf = 0.1 * (1.0 - math.exp(-w * 0.5))  # first-order response to the step
    assert u2[0] == pytest.approx(-rho[0] ** 2 * qf / (rho[0] * qf + 1.0), rel=1e-9)
    assert u2[5] == pytest.approx(-rho[5] ** 2 * 0.1 / (rho[5] * 0.1 + 1.0), rel=1e-9)  # off
    rho = term.estimate()
    assert rho[5] == pytest.approx(plain.estimate()[5])
    assert 1.0 < rho[0] < plain.estimate()[0]  # adaptation integrated |Q_f| < |Q|
    # noise alone hardly moves a filtered estimate: zero-mean alternating Q
    noisy = _adaptive_term(model, gamma=1.0, rho0=0.0, q_filter_rad_s=1.0)
    raw = _adaptive_term(model, gamma=1.0, rho0=0.0)
    for k in range(2500):
        x = [0.05 * (-1) ** k if k else 0.0] * 6
        for a in (noisy, raw):
            a.u2(k * dt, x, q, 0)
            a.adapt(k * dt, x, q, False)
    assert noisy.estimate()[0] < 0.05 * raw.estimate()[0]


def test_adaptive_filter_and_gain_options_are_validated():
    with pytest.raises(ConfigError, match="controller.adaptive.q_filter_rad_s"):
        controller_config(Section({"adaptive": {"q_filter_rad_s": -1}}, "m.yaml", "controller"))
    with pytest.raises(ConfigError, match="controller.adaptive.max_gain_per_s"):
        controller_config(Section({"adaptive": {"max_gain_per_s": 0}}, "m.yaml", "controller"))
    cfg = controller_config(Section({}, "m.yaml", "controller")).adaptive
    assert cfg.q_filter == (0.0,) * 6 and cfg.max_gain == (math.inf,) * 6  # thesis behaviour


def test_pid_integrators_restart_on_the_ground_but_not_in_a_take_off(model):
    """A torque learnt in flight is dropped in ground contact (ArduCopter resets its I terms
    once landed); a climbing reference near the ground keeps integrating (lift-off)."""
    pitched = VehicleState(0.0, (0.0, 0.0, -0.02), (0.0, 0.0, 0.0), (0.0, 0.05, 0.0),
                           (0.0, 0.0, 0.0))

    def fly(ref: Reference, steps: int = 50) -> list:
        c = make_controller(controller_config(Section({"law": "pid"}, "m")), model)
        out = []
        for k in range(steps):
            out.append(c.update(k * 0.004, replace(pitched, t=k * 0.004), ref).command.beta)
        return out

    level = (0.0, 0.0, 0.0)
    air = fly(Reference(position=(0.0, 0.0, -0.02), attitude=level))
    ground = fly(Reference(position=(0.0, 0.0, -0.02), attitude=level, near_ground=True))
    climb = fly(Reference(position=(0.0, 0.0, -0.02), velocity=(0.0, 0.0, -0.5),
                          attitude=level, near_ground=True))
    # the attitude error is the same each step: only an integrator makes the command grow
    assert abs(air[-1][0] - air[1][0]) > 1e-4
    assert ground[-1] == ground[1]
    assert abs(climb[-1][0] - climb[1][0]) > 1e-4
