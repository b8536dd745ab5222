"""The steady-disturbance estimate D_hat removes the steady error a constant disturbance leaves.

On the control model as the plant (autopilot.analysis.reproduce.simulate, the closed loop the
derivation in autopilot/control/bias.py is about), a constant body torque and inertial force
leave the nominal and the mission's adaptive law with a steady attitude and position error;
with the estimate on, the error decays below a stated bound within a stated time (and Q -> 0
with q'' = 0 means D_hat = M^-1 d). Projection, the anti-windup freeze and the ground decay are
unit-tested.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from processes import ROOT

from autopilot.analysis.reproduce import Case, simulate
from autopilot.config import ConfigError, Section
from autopilot.control.bias import BiasEstimate, BiasOptions
from autopilot.control.laws import ControllerConfig, controller_config
from autopilot.mission.schema import load_mission
from autopilot.vehicle.airframe import load_airframe

AIRFRAME = load_airframe("default")
# thesis order: body torque (roll, pitch, yaw) [N m], inertial force (X, Y, Z) [N]; the pitch
# torque is a centre of mass 1.4 cm off the pivots at 30 deg pitch, the Z force a 6 % mass error
TORQUE_FORCE = [0.3, 0.9, -0.2, 3.0, -2.0, 4.0]
GAIN = (16.0, 4.0, 16.0, 4.0, 4.0, 4.0)  # Gamma_j = L2_j^2 / 4 of the gains below
L = (8.0, 4.0, 8.0, 4.0, 4.0, 4.0)
SETTLE_S = 30.0  # s: the nominal law's loop settles within 8 / L2 = 2 s; the adaptive law's
# pitch (L1 6.1, L2 2.76) carries a slow tail while rho_hat, grown in the first transient, leaks
# away (1 / (gamma sigma) ~ 4-10 s)
BOUND = 5e-4  # rad and m (0.03 deg, 0.5 mm): what is left of the error after SETTLE_S


def _fly(config: ControllerConfig, duration: float = SETTLE_S + 10.0):
    return simulate(Case("hover30", config.law, True, duration), AIRFRAME, 250.0, config=config,
                    profile=lambda t: TORQUE_FORCE)


def _with_bias(config: ControllerConfig, on: bool) -> ControllerConfig:
    gain = GAIN if on else (0.0,) * 6
    return replace(config, bias=BiasOptions(gain=gain, bound=(5.0,) * 6))


@pytest.mark.slow
@pytest.mark.parametrize("law", ["nominal", "adaptive"])
def test_a_constant_torque_and_force_leave_no_steady_error_with_the_estimate(law):
    if law == "nominal":
        base = ControllerConfig(law="nominal", l1=L, l2=L, limits=False)
    else:  # the shipped mission's adaptive block, without its actuator-facing filter
        base = replace(load_mission(ROOT / "mission_files" / "pitch_hover_30.yaml").controller,
                       limits=False)
    without = _fly(_with_bias(base, False))
    with_estimate = _fly(_with_bias(base, True))
    late = without.t >= SETTLE_S
    left_without = np.abs(without.error[late]).max(axis=0)
    left_with = np.abs(with_estimate.error[with_estimate.t >= SETTLE_S]).max(axis=0)
    # without the estimate the pitch and position errors stay (a boundary-layer residue at
    # best: the adaptive law's sigma leakage holds rho_hat below what cancels a constant)
    assert left_without[1] > 5 * BOUND and left_without[3:].max() > 5 * BOUND
    assert left_with.max() < BOUND, left_with


def test_projection_keeps_the_estimate_in_its_box():
    est = BiasEstimate(BiasOptions(gain=(10.0,) * 6, bound=(0.5, 1.0, 0.0, 2.0, 2.0, 2.0)))
    for k in range(1000):
        est.adapt(k * 0.01, [100.0, -100.0, 100.0, 1.0, -1.0, 0.0], 1.0, 1.0, False)
    assert est.d_hat[:5] == [0.5, -1.0, 0.0, 2.0, -2.0]
    assert est.d_hat[5] == 0.0


def test_saturation_freezes_the_channels_it_binds_and_the_ground_decays_the_estimate():
    est = BiasEstimate(BiasOptions(gain=(1.0,) * 6, bound=(9.0,) * 6, ground_decay_s=0.5))
    est.adapt(0.0, [1.0] * 6, 1.0, 1.0, False)
    est.adapt(0.1, [1.0] * 6, 1.0, 1.0, False)
    assert est.d_hat == pytest.approx([0.1] * 6)
    est.adapt(0.2, [1.0] * 6, 1.0, 0.5, False)  # force deviation cut: translation holds
    assert est.d_hat == pytest.approx([0.2] * 3 + [0.1] * 3)
    est.adapt(0.3, [1.0] * 6, 0.5, 0.0, False)  # torque cut: everything holds
    assert est.d_hat == pytest.approx([0.2] * 3 + [0.1] * 3)
    for k in range(4, 9):  # 0.5 s on the ground: one time constant
        est.adapt(0.1 * k, [1.0] * 6, 1.0, 1.0, True)
    assert est.d_hat == pytest.approx([0.2 / math.e] * 3 + [0.1 / math.e] * 3)
    assert est.u2() == pytest.approx([-x for x in est.d_hat])


def test_bias_block_errors_name_the_field():
    with pytest.raises(ConfigError, match="bias.bound"):
        controller_config(Section({"bias": {"gain_per_s2": [0, 4, 0, 4, 4, 4]}}, "m.yaml",
                                  "controller"))
    with pytest.raises(ConfigError, match="gain_per_s2"):
        controller_config(Section({"bias": {"gain_per_s2": [1, 2]}}, "m.yaml", "controller"))
    with pytest.raises(ConfigError, match="bias"):
        controller_config(Section({"bias": {"gian_per_s2": 1}}, "m.yaml", "controller"))
