"""The sigma-modified adaptive estimate tracks the disturbance bound |M^-1 d|_j up and down.

On the control model as the plant (the closed loop the factor is derived for) the estimate
settles at the stated factor of a constant bound, per channel, follows the bound when it
doubles and falls when it stops, where (4.49) alone keeps what it learnt. On the SITL plant
(actuator lag, noise, drag: the bound then misses the model error) through the campaign
engine's rows, the same within a stated tolerance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from processes import ROOT

from autopilot.analysis.reproduce import Case, simulate, thesis_trajectory
from autopilot.config import ConfigError, Section
from autopilot.control.adaptive import sigma_for_factor, sigma_settling_factor
from autopilot.control.laws import controller_config
from autopilot.control.model import ControlModel
from autopilot.frames import reference_to_thesis
from autopilot.vehicle.airframe import load_airframe
from harness.campaign.adaptation import CHANNELS, channel_acceleration
from harness.campaign.figures import estimate_vs_bound
from harness.campaign.sampling import draw_run
from harness.campaign.single_run import fly_run
from harness.campaign.spec import load_campaign
from sitl.environment import Disturbance
from sitl.scenario import DisturbanceConfig

AIRFRAME = load_airframe("default")
MODEL = ControlModel(AIRFRAME)
L2 = [8.0, 4.0, 8.0, 4.0, 4.0, 4.0]
FACTOR = 2.0
GAMMA = 20.0


def _config(leakage: str = "sigma", rho_max: float = 5.0):
    adaptive = {"form": "channel", "gamma": GAMMA, "delta0": 1.0, "delta_decay_per_s": 0.5,
                "rho_max": rho_max, "max_gain_per_s": 60, "q_filter_rad_s": 1.0,
                "leakage": leakage}
    if leakage == "sigma":
        adaptive["leakage_factor"] = FACTOR
    return controller_config(Section({"law": "adaptive", "L1": L2, "L2": L2,
                                      "adaptive": adaptive}, "test", "controller"))


@settings(max_examples=200, deadline=None)
@given(st.floats(0.2, 20.0), st.floats(0.5, 30.0), st.floats(5.0, 500.0))
def test_sigma_for_factor_inverts_the_settling_factor(factor, l2, gain):
    sigma = sigma_for_factor(factor, l2, gain)
    assert sigma > 0.0
    assert sigma_settling_factor(sigma, l2, gain) == pytest.approx(factor, rel=1e-9)


def test_leakage_factor_sets_sigma_per_channel_and_refuses_what_it_cannot_mean():
    cfg = _config()
    assert cfg.adaptive.leakage_gain == tuple(sigma_for_factor(FACTOR, k, 60.0) for k in L2)
    base = {"form": "channel", "leakage": "sigma", "leakage_factor": 2, "max_gain_per_s": 60}
    for bad, field in (({"leakage_gain": 0.1}, "leakage_factor"),
                       ({"leakage": "e"}, "leakage_factor"),
                       ({"max_gain_per_s": None}, "leakage_factor")):
        block = {k: v for k, v in {**base, **bad}.items() if v is not None}
        with pytest.raises(ConfigError, match=field):
            controller_config(Section({"adaptive": block}, "test", "controller"))


def _hold_pose() -> list[float]:
    q, _, _ = reference_to_thesis(thesis_trajectory("hover30", 1.0).update(0.0))
    return q


BOUND = np.array([0.3, 0.2, 0.3, 0.5, 0.4, 0.6])  # |M^-1 d|_j: rad/s^2, m/s^2
UP, DOUBLE, OFF, END = 25.0, 50.0, 60.0, 80.0  # s: d = M D, 2 M D, then 0


def _fly_steps(config) -> tuple[np.ndarray, np.ndarray]:
    d1 = MODEL.mass_matrix(_hold_pose()) @ BOUND

    def profile(t: float) -> np.ndarray:
        return d1 if t < UP else 2.0 * d1 if t < OFF else 0.0 * d1

    run = simulate(Case("hover30", "adaptive", True, END), AIRFRAME, rate_hz=250.0,
                   config=config, profile=profile)
    return run.t, run.rho_channels


def _mean(t: np.ndarray, rho: np.ndarray, a: float, b: float) -> np.ndarray:
    return rho[(t >= a) & (t < b)].mean(axis=0)


@pytest.mark.slow
def test_the_estimate_settles_at_the_stated_factor_of_the_bound_up_and_down():
    t, rho = _fly_steps(_config())
    # d = M D at the hold pose is exactly D in the channels the law adapts: the factor is
    # the closed form of sigma_settling_factor, to the 2 % the 250 Hz loop leaves
    assert _mean(t, rho, UP - 5.0, UP) == pytest.approx(FACTOR * BOUND, rel=0.02)
    assert _mean(t, rho, OFF - 5.0, OFF) == pytest.approx(2.0 * FACTOR * BOUND, rel=0.02)
    # once d stops, Q vanishes and rho_j decays at gamma sigma_j: after 4 time constants
    slowest = 1.0 / (GAMMA * min(_config().adaptive.leakage_gain))
    late = rho[t >= OFF + 4.0 * slowest][0]
    assert np.all(late < 0.05 * 2.0 * FACTOR * BOUND)


@pytest.mark.slow
def test_without_leakage_the_estimate_keeps_what_it_learnt():
    t, rho = _fly_steps(_config("none"))
    before, after = _mean(t, rho, OFF - 1.0, OFF), rho[-1]
    assert np.all(after >= before)  # (4.49) only grows
    assert np.all(before > 1.5 * 2.0 * FACTOR * BOUND)  # and far past the bound


def test_a_stopping_disturbance_acts_only_in_its_window():
    d = Disturbance(DisturbanceConfig(force_n=(2.0, 0.0, 0.0), frequency_rad_s=(0.0,) * 6,
                                      phase_rad=(math.pi / 2,) * 6, start_s=1.0, stop_s=3.0))
    assert d.wrench(0.99)[1][0] == 0.0
    assert d.wrench(1.0)[1][0] == pytest.approx(2.0)
    assert d.wrench(2.99)[1][0] == pytest.approx(2.0)
    assert d.wrench(3.0)[1][0] == 0.0


def test_channel_acceleration_is_the_control_models_inverse_mass_matrix():
    rng = np.random.default_rng(5)
    for _ in range(20):
        roll, pitch, yaw = rng.uniform(-0.8, 0.8, 3)
        torque, force = rng.normal(size=3), rng.normal(size=3) * 5.0
        # the same wrench in the thesis frame: FRD -> thesis body and NED -> thesis inertial
        q = [roll, -pitch, -yaw, 0.0, 0.0, 0.0]
        d = [torque[0], -torque[1], -torque[2], force[0], -force[1], -force[2]]
        want = np.abs(np.linalg.solve(MODEL.mass_matrix(q), d))
        got = channel_acceleration(AIRFRAME, (roll, pitch, yaw), tuple(torque), tuple(force))
        assert np.allclose(got, want, rtol=1e-9, atol=1e-12)


SPEC = load_campaign(ROOT / "campaigns" / "pitch_hover_30_leakage.yaml")


def _constant_run() -> int:
    """The first draw of the leakage campaign with a constant disturbance of some size."""
    for index in range(SPEC.runs):
        _, draw = draw_run(SPEC, index)
        if draw["disturbance_frequency_rad_s"] == 0.0 and draw["disturbance_force_n"] > 3.0:
            return index
    raise AssertionError("no constant draw")


@pytest.mark.slow
def test_on_the_sitl_plant_the_campaign_rows_show_the_estimate_following_the_bound(tmp_path):
    index = _constant_run()
    sigma, capped = (fly_run(SPEC, index, law) for law in ("sigma", "capped"))
    png = estimate_vs_bound([sigma, capped], ["sigma", "capped"], FACTOR, tmp_path / "e.png")
    assert png.stat().st_size > 20_000  # two laws' panels drawn
    assert sigma["passed"], sigma["reason"]
    for ch in CHANNELS:
        bound, settled, after = (sigma[f"{k}_{ch}"] for k in ("bound", "rho_hat",
                                                                "rho_hat_after"))
        assert bound > 0.1
        # the stated factor 2 with the plant's noise and its unmodelled dynamics on top
        assert 1.7 * bound < settled < 2.4 * bound, ch
        assert after < 0.4 * settled, ch  # fell once d stopped
        assert capped[f"rho_hat_after_{ch}"] >= 0.99 * capped[f"rho_hat_{ch}"], ch


def test_a_campaign_law_mapping_merges_into_the_missions_block():
    capped = SPEC.mission_for("capped")["controller"]["adaptive"]
    sigma = SPEC.mission_for("sigma")["controller"]["adaptive"]
    assert capped["leakage"] == "none" and sigma["leakage"] == "sigma"
    assert capped["max_gain_per_s"] == sigma["max_gain_per_s"]  # kept from the mission
