"""Airframe parameters: loading and validating the airframe YAML files.

An airframe is a name from ``autopilot/vehicle/airframes/`` (``default``, ``thesis_table``) or a
path to a YAML file. Angles are degrees in YAML and radians in :class:`Airframe`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.config import ConfigError, Section, load_yaml

AIRFRAME_DIR = Path(__file__).parent / "airframes"

# Output functions, in the channel order of SET_ACTUATOR_CONTROL_TARGET controls[0..5].
OUTPUT_FUNCTIONS = ("T1", "T2", "alpha1", "alpha2", "beta1", "beta2")


@dataclass(frozen=True)
class ActuatorLimits:
    """Range, slew rate and first-order lag of one kind of actuator (SI units)."""

    minimum: float  # N or rad
    maximum: float  # N or rad
    rate: float  # N/s or rad/s (inf: unlimited)
    time_constant: float  # s, first-order lag (0: none)


@dataclass(frozen=True)
class OutputChannel:
    """How one actuator maps to a PWM output of a real flight controller."""

    function: str  # one of OUTPUT_FUNCTIONS
    channel: int  # 1-based servo / RC channel
    pwm_min: int  # us, at normalised -1 (tilts) or 0 (thrust)
    pwm_max: int  # us, at normalised +1
    pwm_trim: int  # us, at normalised 0
    reversed: bool  # swap min and max


@dataclass(frozen=True)
class Airframe:
    """Physical parameters of the dual-duct vehicle (thesis Table 1; the YAML files comment
    every assumed value)."""

    name: str
    mass: float  # kg
    gravity: float  # m/s^2
    ixx: float  # kg m^2, body roll inertia
    iyy: float  # kg m^2, body pitch inertia
    izz: float  # kg m^2, body yaw inertia
    l: float  # m, lateral distance of each duct pivot from the centre line  # noqa: E741
    s: float  # m, longitudinal pivot offset (forward of the centre of mass)
    h: float  # m, vertical pivot offset (above the centre of mass, thesis z up)
    gear_half_width: float  # m, half-width of the landing gear's square support polygon
    c: float  # m, fan drag torque per newton of thrust
    k_t: float  # N s^2, thrust coefficient, T = k_t w^2
    rotor_inertia: float  # kg m^2, fan rotor about its spin axis
    duct_inertia: float  # kg m^2, duct about its tilt axes
    thrust: ActuatorLimits  # per duct, N
    alpha: ActuatorLimits  # longitudinal tilt, rad
    beta: ActuatorLimits  # lateral tilt, rad
    outputs: tuple[OutputChannel, ...]  # PWM mapping for real flight controllers
    source: str  # file it was read from

    @property
    def weight(self) -> float:
        """Weight m g [N]."""
        return self.mass * self.gravity


def _limits(sec: Section, key: str, unit: str, angle: bool) -> ActuatorLimits:
    s = sec.section(key)
    scale = math.radians(1.0) if angle else 1.0
    suffix = "_deg" if angle else ""
    lo = s.number(f"min{suffix}")
    hi = s.number(f"max{suffix}")
    if hi <= lo:
        raise s.error(f"max{suffix}", f"must be greater than min{suffix} ({lo} {unit})")
    rate = s.number(f"rate{suffix}_s", math.inf, positive=True) if s.has(f"rate{suffix}_s") \
        else s.raw(f"rate{suffix}_s", math.inf)
    tau = s.number("time_constant_s", 0.0, minimum=0.0, maximum=1.0)
    s.done()
    return ActuatorLimits(lo * scale, hi * scale, rate * scale, tau)


def _outputs(sec: Section) -> tuple[OutputChannel, ...]:
    items = sec.sequence("outputs")
    channels: list[OutputChannel] = []
    for i, item in enumerate(items):
        s = Section(item, sec.source, f"outputs[{i}]")
        function = s.string("function", choices=OUTPUT_FUNCTIONS)
        channel = int(s.number("channel", integer=True, minimum=1, maximum=16))
        pwm_min = int(s.number("pwm_min", 1000, integer=True, minimum=800, maximum=2200))
        pwm_max = int(s.number("pwm_max", 2000, integer=True, minimum=800, maximum=2200))
        default_trim = pwm_min if function.startswith("T") else (pwm_min + pwm_max) // 2
        pwm_trim = int(s.number("pwm_trim", default_trim, integer=True, minimum=800, maximum=2200))
        if not pwm_min < pwm_max:
            raise s.error("pwm_max", f"must be greater than pwm_min ({pwm_min})")
        if not pwm_min <= pwm_trim <= pwm_max:
            raise s.error("pwm_trim", f"must lie within pwm_min..pwm_max ({pwm_min}..{pwm_max})")
        rev = s.boolean("reversed", False)
        s.done()
        channels.append(OutputChannel(function, channel, pwm_min, pwm_max, pwm_trim, rev))
    functions = [c.function for c in channels]
    for f in OUTPUT_FUNCTIONS:
        if functions.count(f) != 1:
            raise sec.error("outputs", f"must map each of {', '.join(OUTPUT_FUNCTIONS)} exactly "
                                       f"once ({f} appears {functions.count(f)} times)")
    numbers = [c.channel for c in channels]
    if len(set(numbers)) != len(numbers):
        raise sec.error("outputs", "two functions share one channel")
    return tuple(sorted(channels, key=lambda c: OUTPUT_FUNCTIONS.index(c.function)))


def resolve_airframe_path(name_or_path: str | Path) -> Path:
    """Map a packaged airframe name (``default``) or a file path to a path."""
    text = str(name_or_path)
    if text.endswith((".yaml", ".yml")) or "/" in text:
        return Path(text)
    return AIRFRAME_DIR / f"{text}.yaml"


def available_airframes() -> list[str]:
    """Names of the packaged airframes."""
    return sorted(p.stem for p in AIRFRAME_DIR.glob("*.yaml"))


def load_airframe(name_or_path: str | Path = "default") -> Airframe:
    """Load and validate an airframe.

    Parameters
    ----------
    name_or_path : str or Path
        A packaged airframe name (see :func:`available_airframes`) or a YAML file path.

    Returns
    -------
    Airframe

    Raises
    ------
    ConfigError
        The file is missing, not YAML, or a field is missing, unknown or out of range.
    """
    path = resolve_airframe_path(name_or_path)
    if not path.exists():
        hint = f"; packaged airframes: {', '.join(available_airframes())}"
        raise ConfigError(str(name_or_path), "", "no such airframe file" + hint)
    return airframe_from_dict(load_yaml(path), str(path))


def airframe_from_dict(data: object, source: str) -> Airframe:
    """Validate an airframe mapping (as read from YAML)."""
    top = Section(data, source)
    name = top.string("name")
    mass = top.number("mass_kg", positive=True, maximum=1000)
    gravity = top.number("gravity_m_s2", positive=True, maximum=30)
    inertia = top.section("inertia_kg_m2")
    ixx = inertia.number("ixx", positive=True)
    iyy = inertia.number("iyy", positive=True)
    izz = inertia.number("izz", positive=True)
    inertia.done()
    geo = top.section("geometry_m")
    arm = geo.number("l", positive=True, maximum=10)
    s = geo.number("s", minimum=-10, maximum=10)
    h = geo.number("h", minimum=-10, maximum=10)
    gear = geo.number("gear_half_width", arm, positive=True, maximum=10)  # feet under the pivots
    geo.done()
    fan = top.section("fan")
    c = fan.number("drag_torque_ratio_m", minimum=0, maximum=1)
    k_t = fan.number("thrust_coefficient_n_s2", positive=True)
    i_r = fan.number("rotor_inertia_kg_m2", minimum=0)
    i_d = fan.number("duct_inertia_kg_m2", minimum=0)
    fan.done()
    act = top.section("actuators")
    thrust = _limits(act, "thrust_n", "N", angle=False)
    alpha = _limits(act, "alpha", "deg", angle=True)
    beta = _limits(act, "beta", "deg", angle=True)
    act.done()
    if thrust.minimum != 0.0:
        raise ConfigError(source, "actuators.thrust_n.min",
                          "must be 0: fans cannot pull, and a cut must stop them")
    for key, lim in (("alpha", alpha), ("beta", beta)):
        if not lim.minimum < 0 < lim.maximum:
            raise ConfigError(source, f"actuators.{key}", "range must include 0 deg")
        if max(-lim.minimum, lim.maximum) > math.radians(180):
            raise ConfigError(source, f"actuators.{key}", "range must lie within -180..180 deg")
    outputs = _outputs(top)
    top.done()
    frame = Airframe(name, mass, gravity, ixx, iyy, izz, arm, s, h, gear, c, k_t, i_r, i_d,
                     thrust, alpha, beta, outputs, source)

    if np.linalg.cond(input_matrix(frame)) > 1e12:
        raise ConfigError(source, "fan.drag_torque_ratio_m",
                          "this geometry cannot produce every torque (N is singular): with the "
                          "pivots through the centre of mass the fans' drag torque is the only "
                          "pitch torque, so it must be > 0")
    return frame


def input_matrix(airframe: Airframe) -> np.ndarray:
    """N of (3.73): body wrench [tau; F] = N u, from torque = sum L_i x F_i + fan drag torques.

    Pivots L_1 = [s, -l, h] (right duct) and L_2 = [s, l, h] (left duct); the right fan spins
    counter-clockwise, the left clockwise (3.46), so drag torques are -c F_1 and +c F_2.
    """
    l, s, h, c = airframe.l, airframe.s, airframe.h, airframe.c  # noqa: E741 (thesis symbol)
    return np.array([
        # u1    u2    u3    u4    u5    u6
        [-c, c, -l, l, -h, -h],  # tau_x
        [h, h, -s, -s, -c, c],  # tau_y
        [l, -l, -c, c, s, s],  # tau_z
        [1.0, 1.0, 0.0, 0.0, 0.0, 0.0],  # F_x
        [0.0, 0.0, 0.0, 0.0, 1.0, 1.0],  # F_y
        [0.0, 0.0, 1.0, 1.0, 0.0, 0.0],  # F_z
    ])
