"""Control laws behind one interface: ``controller.update(t, state, reference) -> ControlOutput``.

* ``nominal`` (4.18), ``robust`` (4.26)/(4.31), ``adaptive`` (4.44)/(4.49)/(4.51) share the
  thesis tracking structure of :mod:`autopilot.control.base`;
* ``pid`` is a cascaded PID baseline.

:func:`controller_config` reads a mission's ``controller:`` block; :func:`make_controller`
builds the law it names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from autopilot.config import Section
from autopilot.control.adaptive import LEAKAGE, AdaptiveOptions, AdaptiveTerm, sigma_for_factor
from autopilot.control.base import Controller, RejectionTerm, TrackingController
from autopilot.control.bias import BiasOptions
from autopilot.control.model import ControlModel
from autopilot.control.nominal import NominalTerm
from autopilot.control.pid import CascadedPid, PidGains
from autopilot.control.prediction import StatePredictor
from autopilot.control.robust import RobustTerm

LAWS = ("nominal", "robust", "adaptive", "pid")

__all__ = ["LAWS", "Controller", "ControllerConfig", "controller_config", "make_controller"]


@dataclass(frozen=True)
class ControllerConfig:
    """Which law, at what rate, with which gains (per axis: roll, pitch, yaw, north, east, down)."""

    law: str = "adaptive"
    rate_hz: float = 250.0  # control loop rate [Hz]
    l1: tuple[float, ...] = (4.0,) * 6  # L1 diagonal [1/s]
    l2: tuple[float, ...] = (4.0,) * 6  # L2 diagonal [1/s]
    robust_rho: float = 10.0  # known bound on ||M^-1 d||
    robust_bound: float = 0.5  # wanted ultimate bound on ||Q||
    adaptive: AdaptiveOptions = field(default_factory=AdaptiveOptions)
    pid: PidGains = field(default_factory=PidGains)
    limits: bool = True  # allocate within actuator limits
    # Hz, low-pass of nu per channel (0: off): measured noise out of the lateral tilts, which
    # carry pitch and the lateral force; roll and yaw, with higher gains, only lightly (at
    # 10 Hz they lost the helix over a jittery link); translation 4 Hz, not 5: with PX4's
    # LOCAL_POSITION_NED at 100 Hz its noise lives longer and 5 Hz let the tilt rates past a
    # quarter of the slew rate RMS (README, "Commands the servos can follow")
    accel_filter_hz: tuple[float, ...] = (20.0, 10.0, 20.0, 4.0, 4.0, 4.0)
    # rate-aware allocation (slew rates as well as ranges): off, it cost tracking when it bound
    # (README, "Commands the servos can follow")
    rate_limits: bool = False
    bias: BiasOptions = field(default_factory=BiasOptions)  # steady-disturbance estimate
    predict: bool = False  # move each state forward by its measured age (StatePredictor)
    predict_channels: tuple[bool, ...] = (True,) * 6  # which channels the prediction moves
    predict_acceleration: bool = True  # with the model's acceleration, else q' alone


def controller_config(sec: Section) -> ControllerConfig:
    """Read and validate a ``controller:`` block (errors name the field).

    ``adaptive:`` keys: ``form`` (channel | scalar), ``gamma``, ``delta0``,
    ``delta_decay_per_s``, ``delta_floor``, ``rho0``, ``rho_max``, ``dead_zone``,
    ``freeze_on_saturation``, ``reset_delta_on_segment``, and the noise additions of
    :mod:`autopilot.control.adaptive`: ``q_filter_rad_s`` (low-pass cutoff on Q per channel,
    0 = off) and ``max_gain_per_s`` (cap on rho_j^2 / delta_j per channel; one number with
    the scalar form), ``leakage`` (none | sigma | e) with either ``leakage_gain`` (sigma or nu,
    one number or one per channel) or, for sigma on the channel form with ``max_gain_per_s``,
    ``leakage_factor``: where the estimate settles over a constant disturbance's bound, from
    which sigma_j follows per channel (:func:`autopilot.control.adaptive.sigma_for_factor`).
    Omitted, they keep the thesis law.

    Actuator feasibility (:mod:`autopilot.control.filters`, :mod:`autopilot.control.allocation`):
    ``accel_filter_hz`` (six low-pass cutoffs on nu [Hz], 0 = off, at most half the control
    rate, on by default; ``accel_filter_hz: 0`` flies the thesis law as written) and
    ``rate_limits`` (rate-aware allocation, off by default).

    Steady disturbances and latency (tracking laws): ``bias:`` with ``gain_per_s2`` (Gamma_j,
    six values, 0 = that channel off), ``bound`` (projection box per channel, rad/s^2 and m/s^2)
    and ``ground_decay_s`` (:mod:`autopilot.control.bias`); ``predict`` (true: each state moved
    forward by its measured age plus half a period, :mod:`autopilot.control.prediction`).
    Omitted, both are off.
    """
    law = sec.string("law", "adaptive", choices=LAWS)
    rate = sec.number("rate_hz", 250.0, minimum=10.0, maximum=2000.0)
    l1 = sec.vector("L1", 6, 4.0, positive=True)
    l2 = sec.vector("L2", 6, 4.0, positive=True)
    rob = sec.section("robust", {})
    rho = rob.number("rho", 10.0, positive=True)
    bound = rob.number("ultimate_bound", 0.5, positive=True)
    rob.done()
    ad = sec.section("adaptive", {})
    form = ad.string("form", "channel", choices=("channel", "scalar"))
    n = 6 if form == "channel" else 1
    ad_d = AdaptiveOptions()  # the one owner of the defaults; per channel they repeat [0]
    rho_max = ad.raw("rho_max", None)
    max_gain = ad.raw("max_gain_per_s", None)
    adaptive = AdaptiveOptions(
        per_channel=form == "channel",
        gamma=ad.number("gamma", ad_d.gamma, minimum=0.0),
        delta0=ad.number("delta0", ad_d.delta0, minimum=0.0),
        delta_decay=ad.number("delta_decay_per_s", ad_d.delta_decay, minimum=0.0),
        delta_floor=ad.number("delta_floor", ad_d.delta_floor, minimum=0.0),
        rho0=ad.number("rho0", ad_d.rho0, minimum=0.0),
        rho_max=ad_d.rho_max[:n] if rho_max is None
        else ad.vector("rho_max", n, positive=True),
        dead_zone=ad.number("dead_zone", ad_d.dead_zone, minimum=0.0),
        freeze_on_saturation=ad.boolean("freeze_on_saturation", ad_d.freeze_on_saturation),
        reset_delta_on_segment=ad.boolean("reset_delta_on_segment", ad_d.reset_delta_on_segment),
        q_filter=ad.vector("q_filter_rad_s", 6, ad_d.q_filter[0], minimum=0.0),
        max_gain=ad_d.max_gain[:n] if max_gain is None
        else ad.vector("max_gain_per_s", n, positive=True),
        leakage=ad.string("leakage", ad_d.leakage, choices=LEAKAGE),
        leakage_gain=ad.vector("leakage_gain", n, ad_d.leakage_gain[0], minimum=0.0),
    )
    adaptive = _leakage_from_factor(ad, adaptive, l2)
    if adaptive.delta0 == 0.0 and adaptive.delta_floor == 0.0:
        raise ad.error("delta_floor", "delta0 and delta_floor cannot both be 0 (division by 0)")
    ad.done()
    pid_sec = sec.section("pid", {})
    pid_kwargs: dict[str, Any] = {}
    for f in fields(PidGains):
        default = getattr(PidGains, f.name)
        if isinstance(default, tuple):
            pid_kwargs[f.name] = pid_sec.vector(f.name, 3, default, minimum=0.0)
        else:
            pid_kwargs[f.name] = pid_sec.number(f.name, default, positive=True)
    pid_sec.done()
    limits = sec.boolean("actuator_limits", True)
    nyquist = rate / 2.0
    d = ControllerConfig()
    accel_filter = sec.vector("accel_filter_hz", 6, list(d.accel_filter_hz), minimum=0.0,
                              maximum=nyquist)
    rate_limits = sec.boolean("rate_limits", d.rate_limits)
    bias = _bias_options(sec.section("bias", {}))
    predict = sec.boolean("predict", d.predict)
    channels = tuple(bool(x) for x in sec.vector("predict_channels", 6, 1.0, minimum=0.0,
                                                  maximum=1.0))
    predict_acc = sec.boolean("predict_acceleration", d.predict_acceleration)
    sec.done()
    return ControllerConfig(law, rate, l1, l2, rho, bound, adaptive, PidGains(**pid_kwargs), limits,
                            accel_filter, rate_limits, bias, predict, channels, predict_acc)


def _bias_options(sec: Section) -> BiasOptions:
    d = BiasOptions()
    gain = sec.vector("gain_per_s2", 6, list(d.gain), minimum=0.0)
    active = any(g > 0.0 for g in gain)
    # the projection box is part of the stability argument (autopilot.control.bias): required
    bound = sec.vector("bound", 6, minimum=0.0) if active else \
        sec.vector("bound", 6, 0.0, minimum=0.0)
    options = BiasOptions(gain=gain, bound=bound,
                          ground_decay_s=sec.number("ground_decay_s", d.ground_decay_s,
                                                    minimum=0.0))
    sec.done()
    return options


def _leakage_from_factor(ad: Section, options: AdaptiveOptions,
                         l2: tuple[float, ...]) -> AdaptiveOptions:
    """``leakage_factor`` f: sigma_j per channel so that rho_j settles at f |M^-1 d|_j."""
    factor = ad.raw("leakage_factor", None)
    if factor is None:
        return options
    f = ad.number("leakage_factor", positive=True)
    if ad.raw("leakage_gain", None) is not None:
        raise ad.error("leakage_factor", "give leakage_factor or leakage_gain, not both")
    if options.leakage != "sigma" or not options.per_channel:
        raise ad.error("leakage_factor", "needs leakage: sigma and form: channel")
    if not all(math.isfinite(g) for g in options.max_gain):
        raise ad.error("leakage_factor", "needs max_gain_per_s (without a gain cap the "
                       "estimate does not settle in proportion to the bound)")
    return replace(options, leakage_gain=tuple(
        sigma_for_factor(f, k, g) for k, g in zip(l2, options.max_gain, strict=True)))


def make_controller(config: ControllerConfig, model: ControlModel) -> Controller:
    """Build the controller a configuration names."""
    if config.law == "pid":
        return CascadedPid(model, config.pid, config.limits)
    term: RejectionTerm
    if config.law == "nominal":
        term = NominalTerm()
    elif config.law == "robust":
        term = RobustTerm(config.robust_rho, config.robust_bound, min(config.l2))
    else:
        term = AdaptiveTerm(model, config.adaptive)
    predictor = StatePredictor(model, 0.5 / config.rate_hz, config.predict_channels,
                               config.predict_acceleration) if config.predict else None
    return TrackingController(config.law, model, list(config.l1), list(config.l2), term,
                              config.limits, list(config.accel_filter_hz), config.rate_limits,
                              config.bias, predictor)
