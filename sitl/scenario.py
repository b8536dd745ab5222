"""SITL scenario settings: the ``sim:`` and ``initial:`` blocks of a mission file.

Everything is NED / body FRD and SI inside; YAML angles are degrees (keys ending ``_deg``).
Every block and key is optional; an unknown key or a wrong type raises
:class:`~autopilot.config.ConfigError` naming the file and the dotted field.

YAML schema (defaults shown)::

    sim:
      rate_hz: 1000              # Hz, physics rate (fixed-step RK4)
      seed: 0                    # seed of every random generator of the plant
      effects:                   # each physical extra on its own switch
        actuator_dynamics: true  # first-order lag and rate limits (ranges always hold)
        gyroscopic: true         # spinning tilting fans, thesis (3.35)-(3.42)
        reaction: true           # duct tilt reaction moments, thesis (3.43)
        drag: true               # body drag on the air-relative velocity
        wind: true               # mean wind, gusts and Dryden turbulence
        disturbance: true        # generalized wrench d(t)
        ground: true             # flat ground at z = 0 NED
      drag:
        linear_n_s_m: [0, 0, 0]            # N s/m, per body FRD axis
        quadratic_n_s2_m2: [0.2, 0.2, 0.3] # N s^2/m^2, per body FRD axis
      wind:
        mean_m_s: [0, 0, 0]                # m/s, NED
        gusts:                             # 1-cosine gusts
          - {start_s: 5, duration_s: 2, amplitude_m_s: [3, 0, 0]}
        turbulence:                        # Dryden, MIL-F-8785C forms, NED axes
          sigma_m_s: [0, 0, 0]             # m/s, standard deviation per axis
          length_m: [200, 200, 50]         # m, scale lengths L_u, L_v, L_w
          airspeed_m_s: null               # m/s, V in L/V; null: max(|mean wind|, 1)
      disturbance:                         # d_j(t) = amplitude_j sin(frequency_j t + phase_j)
        torque_n_m: [0, 0, 0]              # N m, body FRD
        force_n: [0, 0, 0]                 # N, NED
        frequency_rad_s: 1.0               # rad/s, one number or six (torque xyz, force xyz)
        phase_deg: 0.0                     # deg, one number or six
        start_s: 0.0                       # s of simulation time, d(t) acts from here ...
        stop_s: null                       # s ... to here (null or omitted: never stops)
      sensors:
        attitude_noise_deg: 0.0            # deg, std of roll, pitch, yaw
        rate_noise_deg_s: 0.0              # deg/s, std of p, q, r
        position_noise_m: 0.0              # m, std per NED axis
        velocity_noise_m_s: 0.0            # m/s, std per NED axis
        attitude_bias_deg: [0, 0, 0]       # deg
        rate_bias_deg_s: [0, 0, 0]         # deg/s
        position_bias_m: [0, 0, 0]         # m
        velocity_bias_m_s: [0, 0, 0]       # m/s
        latency_s: 0.0                     # s, age of every published sample
      ground:
        friction: 0.5                      # Coulomb coefficient, translation and yaw
      faults:                              # injected by the SITL's flight controller
        telemetry_freeze:                  # no ATTITUDE/LOCAL_POSITION_NED to the companion
          - {start_s: 10, duration_s: 1}   # s sim time; physics and the GCS stream go on
      failsafe:                            # the flight controller's (CLI flags override)
        offboard_loss_timeout_s: 0.5       # s sim time without a valid command (COM_OF_LOSS_T)
        action: disarm                     # disarm, hold-trim or land (COM_OBL_RC_ACT)
    initial:                               # read by autopilot.mission.initial, bounds there
      position_m: [0, 0, 0]                # m, NED; z < 0 starts in the air, 0 on the ground
      velocity_m_s: [0, 0, 0]              # m/s, NED
      attitude_deg: [0, 0, 0]              # deg, roll, pitch, yaw (ZYX); tilted on the ground:
                                           # a pad sloped to it, until lift-off
      rates_deg_s: [0, 0, 0]               # deg/s, body FRD p, q, r

To add a subsection, add a frozen dataclass, a field on :class:`SimConfig` and one
``_parse_*`` call in :meth:`SimConfig.from_dict`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from autopilot.config import ConfigError, Section, load_yaml
from autopilot.mission.initial import InitialState, parse_initial
from autopilot.types import ZERO3, Vec3
from sitl.flight_controller.failsafe_config import (
    FAILSAFE_ACTIONS,
    MAX_OFFBOARD_LOSS_TIMEOUT_S,
    FailsafeConfig,
)

_DEG = math.pi / 180.0


def _deg3(v: tuple[float, ...]) -> Vec3:
    return (v[0] * _DEG, v[1] * _DEG, v[2] * _DEG)


@dataclass(frozen=True)
class Effects:
    """Switches of the physical extras beyond the thesis control model."""

    actuator_dynamics: bool = True  # first-order lag and rate limits
    gyroscopic: bool = True  # spinning tilting fans, thesis (3.35)-(3.42)
    reaction: bool = True  # duct tilt reaction moments, thesis (3.43)
    drag: bool = True  # body drag on the air-relative velocity
    wind: bool = True  # mean wind, gusts, Dryden turbulence
    disturbance: bool = True  # generalized wrench d(t)
    ground: bool = True  # ground contact at z = 0 NED


@dataclass(frozen=True)
class DragConfig:
    """Body drag per FRD axis: f = -(k_lin v + k_quad |v| v), v air-relative (ASSUMED values)."""

    linear_n_s_m: Vec3 = ZERO3  # N s/m
    quadratic_n_s2_m2: Vec3 = (0.2, 0.2, 0.3)  # N s^2/m^2, about 1/2 rho C_d A


@dataclass(frozen=True)
class Gust:
    """A 1-cosine gust: w(t) = A/2 (1 - cos(2 pi (t - start)/duration)) inside the window."""

    start_s: float  # s
    duration_s: float  # s
    amplitude_m_s: Vec3  # m/s, NED peak


@dataclass(frozen=True)
class TurbulenceConfig:
    """Dryden turbulence per NED axis (u north, v east, w down)."""

    sigma_m_s: Vec3 = ZERO3  # m/s, standard deviation
    length_m: Vec3 = (200.0, 200.0, 50.0)  # m, scale lengths L_u, L_v, L_w
    airspeed_m_s: float | None = None  # m/s, V of the time constants L/V; None: max(|mean|, 1)


@dataclass(frozen=True)
class WindConfig:
    """Wind in NED: mean + gusts + turbulence."""

    mean_m_s: Vec3 = ZERO3  # m/s, NED
    gusts: tuple[Gust, ...] = ()
    turbulence: TurbulenceConfig = field(default_factory=TurbulenceConfig)


@dataclass(frozen=True)
class DisturbanceConfig:
    """Generalized disturbance d(t) of thesis (3.49): a_j sin(w_j t + phi_j) per axis."""

    torque_n_m: Vec3 = ZERO3  # N m, body FRD amplitudes
    force_n: Vec3 = ZERO3  # N, NED amplitudes
    frequency_rad_s: tuple[float, ...] = (1.0,) * 6  # rad/s, 6: torque xyz then force xyz
    phase_rad: tuple[float, ...] = (0.0,) * 6  # rad, 6 as frequency_rad_s (YAML: phase_deg)
    start_s: float = 0.0  # s of simulation time: d(t) acts from here ...
    stop_s: float = math.inf  # s ... until here (a disturbance that stops, for the leakage)


@dataclass(frozen=True)
class SensorConfig:
    """Noise (Gaussian std), constant bias and latency of the published state."""

    attitude_noise_rad: float = 0.0  # rad (YAML: attitude_noise_deg)
    rate_noise_rad_s: float = 0.0  # rad/s (YAML: rate_noise_deg_s)
    position_noise_m: float = 0.0  # m
    velocity_noise_m_s: float = 0.0  # m/s
    attitude_bias_rad: Vec3 = ZERO3  # rad, roll, pitch, yaw
    rate_bias_rad_s: Vec3 = ZERO3  # rad/s, p, q, r
    position_bias_m: Vec3 = ZERO3  # m, NED
    velocity_bias_m_s: Vec3 = ZERO3  # m/s, NED
    latency_s: float = 0.0  # s


@dataclass(frozen=True)
class GroundConfig:
    """Flat ground at z = 0 NED: inelastic contact with Coulomb friction, the vehicle on its
    landing gear (airframe ``gear_half_width``; :func:`sitl.dynamics.ground_contact`)."""

    friction: float = 0.5  # friction coefficient (translation; yaw with lever arm l)


@dataclass(frozen=True)
class Window:
    """A time window of simulation time."""

    start_s: float  # s
    duration_s: float  # s

    def contains(self, t: float) -> bool:
        """True when ``start_s <= t < start_s + duration_s``."""
        return self.start_s <= t < self.start_s + self.duration_s


@dataclass(frozen=True)
class FaultsConfig:
    """Faults the SITL's flight controller injects (the plant is unaffected)."""

    telemetry_freeze: tuple[Window, ...] = ()  # no state messages to the companion

    def telemetry_frozen(self, t: float) -> bool:
        """True when the companion's state stream is frozen at sim time ``t`` [s]."""
        return any(w.contains(t) for w in self.telemetry_freeze)


@dataclass(frozen=True)
class SimConfig:
    """Everything the plant needs besides the airframe."""

    rate_hz: float = 1000.0  # Hz, physics rate
    seed: int = 0  # seed of every random generator
    effects: Effects = field(default_factory=Effects)
    drag: DragConfig = field(default_factory=DragConfig)
    wind: WindConfig = field(default_factory=WindConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    ground: GroundConfig = field(default_factory=GroundConfig)
    faults: FaultsConfig = field(default_factory=FaultsConfig)
    failsafe: FailsafeConfig = field(default_factory=FailsafeConfig)  # sim.failsafe filled in
    initial: InitialState = field(default_factory=InitialState)
    source: str = "(defaults)"  # file the settings came from

    @property
    def dt(self) -> float:
        """Physics step [s]."""
        return 1.0 / self.rate_hz

    @classmethod
    def ideal(cls, **changes: Any) -> SimConfig:
        """Every extra off: the plant reduces to the thesis rigid body (consistency test).

        Parameters
        ----------
        **changes
            Fields to override, as for :func:`dataclasses.replace`.
        """
        off = Effects(actuator_dynamics=False, gyroscopic=False, reaction=False, drag=False,
                      wind=False, disturbance=False, ground=False)
        return dataclasses.replace(cls(effects=off, source="(ideal)"), **changes)

    def shifted_start(self, north_m: float, east_m: float, yaw_deg: float) -> SimConfig:
        """The same scenario with the vehicle put down ``north_m``, ``east_m`` [m] and
        ``yaw_deg`` [deg] away from its ``initial`` pose (``--start-offset``)."""
        if not all(math.isfinite(v) for v in (north_m, east_m, yaw_deg)):
            raise ValueError("start offset must be finite")
        init = self.initial
        n, e, d = init.position_m
        roll, pitch, yaw = init.attitude_rad
        yaw = math.remainder(yaw + math.radians(yaw_deg), 2.0 * math.pi)
        moved = dataclasses.replace(init, position_m=(n + north_m, e + east_m, d),
                                    attitude_rad=(roll, pitch, yaw))
        return dataclasses.replace(self, initial=moved)

    @classmethod
    def from_mission(cls, path: str | Path) -> SimConfig:
        """Read the ``sim:`` and ``initial:`` blocks of a mission file (other keys are ignored).

        Parameters
        ----------
        path : str or Path
            Mission YAML file.

        Raises
        ------
        ConfigError
            Unreadable file or a bad field in either block.
        """
        data = load_yaml(path)
        source = str(path)
        if data is not None and not isinstance(data, dict):
            raise ConfigError(source, "(top level)", "must be a mapping of key: value")
        data = data or {}
        return cls.from_dict(data.get("sim"), data.get("initial"), source)

    @classmethod
    def from_dict(cls, sim: Any, initial: Any = None, source: str = "(dict)") -> SimConfig:
        """Validate a ``sim:`` block and an ``initial:`` block (either may be None).

        Parameters
        ----------
        sim : mapping or None
            The ``sim:`` block as read from YAML.
        initial : mapping or None
            The ``initial:`` block as read from YAML.
        source : str
            File name used in error messages.

        Raises
        ------
        ConfigError
            An unknown key, a wrong type or a value out of range, naming the field.
        """
        top = Section(sim, source, "sim")
        rate_hz = top.number("rate_hz", 1000.0, minimum=50.0, maximum=100000.0)
        seed = int(top.number("seed", 0, integer=True, minimum=0))
        config = cls(
            rate_hz=rate_hz,
            seed=seed,
            effects=_parse_effects(top.section("effects", None)),
            drag=_parse_drag(top.section("drag", None)),
            wind=_parse_wind(top.section("wind", None)),
            disturbance=_parse_disturbance(top.section("disturbance", None)),
            sensors=_parse_sensors(top.section("sensors", None)),
            ground=_parse_ground(top.section("ground", None)),
            faults=_parse_faults(top.section("faults", None)),
            failsafe=_parse_failsafe(top.section("failsafe", None)),
            initial=parse_initial(Section(initial, source, "initial")),
            source=source,
        )
        top.done()
        return config


def _parse_effects(s: Section) -> Effects:
    d = Effects()
    out = Effects(**{f.name: s.boolean(f.name, getattr(d, f.name))
                     for f in dataclasses.fields(Effects)})
    s.done()
    return out


def _parse_drag(s: Section) -> DragConfig:
    d = DragConfig()
    out = DragConfig(
        linear_n_s_m=s.vector3("linear_n_s_m", d.linear_n_s_m, minimum=0.0),
        quadratic_n_s2_m2=s.vector3("quadratic_n_s2_m2", d.quadratic_n_s2_m2, minimum=0.0),
    )
    s.done()
    return out


def _parse_wind(s: Section) -> WindConfig:
    mean = s.vector3("mean_m_s", ZERO3, minimum=-100.0, maximum=100.0)
    gusts = []
    for i, item in enumerate(s.sequence("gusts", [])):
        g = Section(item, s.source, s.field(f"gusts[{i}]"))
        gusts.append(Gust(start_s=g.number("start_s", minimum=0.0),
                          duration_s=g.number("duration_s", positive=True),
                          amplitude_m_s=g.vector3("amplitude_m_s", minimum=-100.0,
                                                 maximum=100.0)))
        g.done()
    t = s.section("turbulence", None)
    td = TurbulenceConfig()
    airspeed = t.raw("airspeed_m_s", None)
    if airspeed is not None:
        airspeed = t.number("airspeed_m_s", positive=True, maximum=200.0)
    turbulence = TurbulenceConfig(
        sigma_m_s=t.vector3("sigma_m_s", td.sigma_m_s, minimum=0.0, maximum=50.0),
        length_m=t.vector3("length_m", td.length_m, positive=True),
        airspeed_m_s=airspeed,
    )
    t.done()
    s.done()
    return WindConfig(mean_m_s=mean, gusts=tuple(gusts), turbulence=turbulence)


def _parse_disturbance(s: Section) -> DisturbanceConfig:
    out = DisturbanceConfig(
        torque_n_m=s.vector3("torque_n_m", ZERO3, minimum=-1000.0, maximum=1000.0),
        force_n=s.vector3("force_n", ZERO3, minimum=-10000.0, maximum=10000.0),
        frequency_rad_s=s.vector("frequency_rad_s", 6, 1.0, minimum=0.0, maximum=10000.0),
        phase_rad=tuple(p * _DEG for p in s.vector("phase_deg", 6, 0.0)),
        start_s=s.number("start_s", 0.0, minimum=0.0),
        stop_s=math.inf if s.raw("stop_s", None) is None else s.number("stop_s", minimum=0.0),
    )
    if out.stop_s <= out.start_s:
        raise s.error("stop_s", f"must be after start_s {out.start_s:g}, got {out.stop_s:g}")
    s.done()
    return out


def _parse_sensors(s: Section) -> SensorConfig:
    out = SensorConfig(
        attitude_noise_rad=s.number("attitude_noise_deg", 0.0, minimum=0.0, maximum=90.0) * _DEG,
        rate_noise_rad_s=s.number("rate_noise_deg_s", 0.0, minimum=0.0, maximum=1000.0) * _DEG,
        position_noise_m=s.number("position_noise_m", 0.0, minimum=0.0, maximum=100.0),
        velocity_noise_m_s=s.number("velocity_noise_m_s", 0.0, minimum=0.0, maximum=100.0),
        attitude_bias_rad=s.vector3("attitude_bias_deg", ZERO3, minimum=-90.0, maximum=90.0,
                                    scale=_DEG),
        rate_bias_rad_s=s.vector3("rate_bias_deg_s", ZERO3, scale=_DEG),
        position_bias_m=s.vector3("position_bias_m", ZERO3),
        velocity_bias_m_s=s.vector3("velocity_bias_m_s", ZERO3),
        latency_s=s.number("latency_s", 0.0, minimum=0.0, maximum=5.0),
    )
    s.done()
    return out


def _parse_ground(s: Section) -> GroundConfig:
    out = GroundConfig(friction=s.number("friction", GroundConfig.friction, minimum=0.0,
                                         maximum=10.0))
    s.done()
    return out


def _parse_faults(s: Section) -> FaultsConfig:
    windows = []
    for i, item in enumerate(s.sequence("telemetry_freeze", [])):
        w = Section(item, s.source, s.field(f"telemetry_freeze[{i}]"))
        windows.append(Window(start_s=w.number("start_s", minimum=0.0),
                              duration_s=w.number("duration_s", positive=True)))
        w.done()
    s.done()
    return FaultsConfig(telemetry_freeze=tuple(windows))


def _parse_failsafe(s: Section) -> FailsafeConfig:
    """The flight controller's settings with the block's keys (null keeps a default)."""
    d = FailsafeConfig()
    timeout, action = d.offboard_loss_timeout_s, d.action
    if s.raw("offboard_loss_timeout_s", None) is not None:
        timeout = s.number("offboard_loss_timeout_s", positive=True,
                           maximum=MAX_OFFBOARD_LOSS_TIMEOUT_S)
    if s.raw("action", None) is not None:
        action = s.string("action", choices=FAILSAFE_ACTIONS)
    s.done()
    return dataclasses.replace(d, offboard_loss_timeout_s=timeout, action=action)


