"""Control laws behind the common interface: wrapping, configuration, adaptive behaviour."""

import math

import pytest

from autopilot.airframe import load_airframe
from autopilot.config import ConfigError, Section
from autopilot.control import controller_config, make_controller
from autopilot.control.robust import robust_gain
from autopilot.model import ControlModel
from autopilot.types import Reference, VehicleState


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
