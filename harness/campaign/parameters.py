"""What a campaign may vary: each parameter, its unit, and where it lands in a run's files.

A run is three documents as they would be written to disk: the plant's airframe mapping (the
controller keeps the mission's nominal airframe), the mission's ``sim:`` block and its
``initial:`` block. A :class:`Parameter` edits one of them with its drawn value, so the
in-process flight and its MAVLink replay read the very same files. Scales multiply the
nominal value, offsets add to it, the rest set it. Parameters named ``gust_*`` besides
``gust_m_s`` only shape the gust that ``gust_m_s`` adds.

To add a parameter, add one :class:`Parameter` to :data:`PARAMETERS` with a function that edits
the documents.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

Documents = dict[str, Any]  # {"airframe": mapping, "sim": mapping, "initial": mapping}
Draw = dict[str, float]  # parameter name -> drawn value


@dataclass(frozen=True)
class Parameter:
    """One thing a campaign can vary."""

    name: str
    unit: str  # of the drawn value ("x" for a scale factor)
    what: str  # one line for the README and error messages
    edit: Callable[[Documents, float, Draw], None]
    minimum: float = -math.inf  # bounds of a meaningful value
    maximum: float = math.inf
    needs_effect: str | None = None  # the sim.effects switch that must be on


def _node(doc: dict, *keys: str) -> dict:
    """The nested mapping at ``keys``, created where missing."""
    for key in keys:
        doc = doc.setdefault(key, {})
    return doc


def _scale(*path: str) -> Callable[[Documents, float, Draw], None]:
    def edit(docs: Documents, x: float, _draw: Draw) -> None:
        node = _node(docs[path[0]], *path[1:-1])
        node[path[-1]] = float(node[path[-1]]) * x
    return edit


def _offset(*path: str, index: int | None = None) -> Callable[[Documents, float, Draw], None]:
    def edit(docs: Documents, x: float, _draw: Draw) -> None:
        node = _node(docs[path[0]], *path[1:-1])
        if index is None:
            node[path[-1]] = float(node.get(path[-1], 0.0)) + x
        else:
            v = [float(c) for c in _vector(node.get(path[-1], 0.0), 3)]
            v[index] += x
            node[path[-1]] = v
    return edit


def _set(*path: str, length: int | None = None, index: int | None = None,
         ) -> Callable[[Documents, float, Draw], None]:
    def edit(docs: Documents, x: float, _draw: Draw) -> None:
        node = _node(docs[path[0]], *path[1:-1])
        if index is not None:
            v = [float(c) for c in _vector(node.get(path[-1], 0.0), 3)]
            v[index] = x
            node[path[-1]] = v
        else:
            node[path[-1]] = [x] * length if length else x
    return edit


def _vector(value: Any, length: int) -> list[float]:
    return [value] * length if isinstance(value, (int, float)) else list(value)


def _both_tilts(key: str) -> Callable[[Documents, float, Draw], None]:
    def edit(docs: Documents, x: float, _draw: Draw) -> None:
        for tilt in ("alpha", "beta"):
            node = _node(docs["airframe"], "actuators", tilt)
            if key in node:
                node[key] = float(node[key]) * x
    return edit


def _inertia(docs: Documents, x: float, _draw: Draw) -> None:
    inertia = _node(docs["airframe"], "inertia_kg_m2")
    for key in ("ixx", "iyy", "izz"):
        inertia[key] = float(inertia[key]) * x


def _noise(docs: Documents, x: float, _draw: Draw) -> None:
    sensors = _node(docs["sim"], "sensors")
    for key in ("attitude_noise_deg", "rate_noise_deg_s", "position_noise_m",
                "velocity_noise_m_s"):
        if key in sensors:
            sensors[key] = float(sensors[key]) * x


GUST_START_DEFAULT_S = 15.0  # s, simulation time (inside pitch_hover_30's scored hold)
GUST_DURATION_DEFAULT_S = 2.0  # s


def _gust(docs: Documents, x: float, draw: Draw) -> None:
    heading = math.radians(draw.get("gust_direction_deg", 0.0))
    gusts = _node(docs["sim"], "wind").setdefault("gusts", [])
    gusts.append({"start_s": draw.get("gust_start_s", GUST_START_DEFAULT_S),
                  "duration_s": draw.get("gust_duration_s", GUST_DURATION_DEFAULT_S),
                  "amplitude_m_s": [x * math.cos(heading), x * math.sin(heading), 0.0]})


def _shapes_gust(_docs: Documents, _x: float, _draw: Draw) -> None:
    """Read by ``gust_m_s``."""


_P = Parameter
PARAMETERS: dict[str, Parameter] = {p.name: p for p in (
    # the plant's airframe (the controller keeps the nominal one)
    _P("mass_scale", "x", "mass factor", _scale("airframe", "mass_kg"), 0.1, 10.0),
    _P("inertia_scale", "x", "factor on ixx, iyy, izz", _inertia, 0.1, 10.0),
    _P("com_s_m", "m", "added to the pivots' longitudinal offset s (centre of mass moved aft)",
       _offset("airframe", "geometry_m", "s"), -1.0, 1.0),
    _P("com_h_m", "m", "added to the pivots' height h above the centre of mass",
       _offset("airframe", "geometry_m", "h"), -1.0, 1.0),
    _P("k_t_scale", "x", "thrust coefficient k_T factor",
       _scale("airframe", "fan", "thrust_coefficient_n_s2"), 0.1, 10.0),
    _P("c_scale", "x", "fan drag torque ratio c factor",
       _scale("airframe", "fan", "drag_torque_ratio_m"), 0.01, 10.0),
    _P("thrust_time_constant_scale", "x", "fan spin-up lag factor",
       _scale("airframe", "actuators", "thrust_n", "time_constant_s"), 0.0, 20.0),
    _P("tilt_time_constant_scale", "x", "tilt servo lag factor (alpha and beta)",
       _both_tilts("time_constant_s"), 0.0, 20.0),
    _P("tilt_rate_scale", "x", "tilt servo slew-rate limit factor (alpha and beta)",
       _both_tilts("rate_deg_s"), 0.05, 20.0),
    # the scenario
    _P("wind_north_m_s", "m/s", "mean wind, north", _set("sim", "wind", "mean_m_s", index=0),
       -100.0, 100.0, "wind"),
    _P("wind_east_m_s", "m/s", "mean wind, east", _set("sim", "wind", "mean_m_s", index=1),
       -100.0, 100.0, "wind"),
    _P("gust_m_s", "m/s", "peak of one horizontal 1-cosine gust", _gust, 0.0, 100.0, "wind"),
    _P("gust_direction_deg", "deg", "direction the gust blows to (0 north, 90 east)",
       _shapes_gust),
    _P("gust_start_s", "s", f"gust start, simulation time (default {GUST_START_DEFAULT_S:g})",
       _shapes_gust, 0.0),
    _P("gust_duration_s", "s", f"gust duration (default {GUST_DURATION_DEFAULT_S:g})",
       _shapes_gust, 0.01),
    _P("turbulence_sigma_m_s", "m/s", "Dryden turbulence std, every axis",
       _set("sim", "wind", "turbulence", "sigma_m_s", length=3), 0.0, 50.0, "wind"),
    _P("disturbance_torque_n_m", "N m", "d(t) torque amplitude, every body axis",
       _set("sim", "disturbance", "torque_n_m", length=3), -1000.0, 1000.0, "disturbance"),
    _P("disturbance_force_n", "N", "d(t) force amplitude, every NED axis",
       _set("sim", "disturbance", "force_n", length=3), -10000.0, 10000.0, "disturbance"),
    _P("disturbance_frequency_rad_s", "rad/s", "d(t) frequency, every channel",
       _set("sim", "disturbance", "frequency_rad_s"), 0.0, 10000.0, "disturbance"),
    _P("disturbance_phase_deg", "deg", "d(t) phase, every channel",
       _set("sim", "disturbance", "phase_deg")),
    _P("disturbance_start_s", "s", "d(t) acts from this simulation time",
       _set("sim", "disturbance", "start_s"), 0.0, 1e6, "disturbance"),
    _P("disturbance_stop_s", "s", "d(t) stops at this simulation time",
       _set("sim", "disturbance", "stop_s"), 0.0, 1e6, "disturbance"),
    _P("sensor_noise_scale", "x", "factor on every sensor noise std of the mission", _noise,
       0.0, 100.0),
    _P("roll_bias_deg", "deg", "attitude bias, roll",
       _set("sim", "sensors", "attitude_bias_deg", index=0), -90.0, 90.0),
    _P("pitch_bias_deg", "deg", "attitude bias, pitch",
       _set("sim", "sensors", "attitude_bias_deg", index=1), -90.0, 90.0),
    _P("position_bias_m", "m", "position bias, every NED axis",
       _set("sim", "sensors", "position_bias_m", length=3)),
    _P("sensor_latency_s", "s", "age of every published sample (resolution: the control "
       "period)", _set("sim", "sensors", "latency_s"), 0.0, 5.0),
    # the initial pose (the mission starts there too, as it does where the vehicle sits)
    _P("initial_north_m", "m", "start position offset, north",
       _offset("initial", "position_m", index=0)),
    _P("initial_east_m", "m", "start position offset, east",
       _offset("initial", "position_m", index=1)),
    _P("initial_yaw_deg", "deg", "start heading offset",
       _offset("initial", "attitude_deg", index=2), -180.0, 180.0),
)}


def apply_draw(docs: Documents, draw: Draw) -> None:
    """Edit a run's documents with every drawn value (in place), gust shapes first."""
    for name, value in draw.items():
        PARAMETERS[name].edit(docs, float(value), draw)
