"""The campaign spec: a YAML file validated like a mission (errors name the file and field).

Schema (``campaigns/pitch_hover_30.yaml`` is a complete example)::

    name: pitch_hover_30_robustness   # default: the file name
    description: ...
    mission: ../mission_files/pitch_hover_30.yaml   # relative to this file
    runs: 200                         # parameter draws; every law flies each draw
    seed: 2026                        # with the run index, seeds every draw and the plant
    laws:                             # name: controller keys over the mission's controller:
      adaptive: {}                    #   (omitted: the mission's own law, under its name)
      robust: {law: robust}
      capped: {adaptive: {leakage: none}}  #   a mapping merges into the mission's one
    parameters:                       # harness.campaign.parameters.PARAMETERS, each one of
      mass_scale: {uniform: [0.85, 1.15]}    # uniform: [low, high]
      com_s_m: {normal: [0.0, 0.01]}         # normal: [mean, std], clipped to the bounds
      sensor_latency_s: {choice: [0, 0.004, 0.008]}
      gust_start_s: {value: 16}              # a constant

The mission and the airframe it names are read once, here; runs get their contents, so Dask
workers elsewhere need the package but not the mission file. The controller's nominal airframe
is named: a packaged one (``default``) by its name, a file of the user's by its absolute path,
which workers on other machines must see too (a shared file system).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from autopilot.config import ConfigError, Section, load_yaml
from autopilot.mission.schema import mission_from_dict
from autopilot.vehicle.airframe import AIRFRAME_DIR, resolve_airframe_path
from harness.campaign.parameters import PARAMETERS
from harness.campaign.table import METRICS
from sitl.scenario import SimConfig

DISTRIBUTIONS = ("uniform", "normal", "choice", "value")
MAX_RUNS = 1_000_000


@dataclass(frozen=True)
class Distribution:
    """How one parameter is drawn."""

    name: str  # a key of PARAMETERS
    kind: str  # one of DISTRIBUTIONS
    args: tuple[float, ...]  # uniform (low, high), normal (mean, std), choice values, value


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign."""

    name: str
    description: str
    source: str  # the spec file
    mission_source: str  # the mission file
    mission_data: dict  # the mission's mapping; airframe: a packaged name or an absolute path
    airframe_data: dict  # the nominal airframe's mapping: the plant's before perturbation
    runs: int
    seed: int
    laws: tuple[tuple[str, dict], ...]  # (name, controller keys over the mission's)
    parameters: tuple[Distribution, ...]

    @property
    def law_names(self) -> list[str]:
        """The laws' names, in the spec's order."""
        return [name for name, _ in self.laws]

    @property
    def varied(self) -> list[str]:
        """Names of the parameters that are drawn (not constants)."""
        return [d.name for d in self.parameters if d.kind != "value"]

    def fingerprint(self) -> str:
        """A hash of everything that decides the runs' results (not ``runs``)."""
        # a results table of other columns is another campaign
        body = json.dumps([METRICS, self.mission_data, self.airframe_data, self.seed,
                           [list(law) for law in self.laws],
                           [[d.name, d.kind, list(d.args)] for d in self.parameters]],
                          sort_keys=True, default=str)
        return hashlib.sha256(body.encode()).hexdigest()[:16]

    def mission_for(self, law: str) -> dict:
        """A copy of the mission mapping with ``law``'s controller keys over its controller
        block; a mapping merges into the mission's mapping of that key (``adaptive: {leakage:
        none}`` changes one key of the adaptive block), anything else replaces it."""
        data = copy.deepcopy(self.mission_data)
        data["controller"] = _merged(data.get("controller") or {}, dict(self.laws)[law])
        return data


def _merged(base: dict, over: dict) -> dict:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def load_campaign(path: str | Path, runs: int | None = None) -> CampaignSpec:
    """Read and validate a campaign spec.

    Parameters
    ----------
    path : str or Path
        The spec YAML.
    runs : int, optional
        Overrides the spec's ``runs``.

    Raises
    ------
    ConfigError
        A missing or bad field, naming the file and the dotted field.
    """
    path = Path(path)
    if not path.exists():
        raise ConfigError(str(path), "", "no such campaign file")
    return campaign_from_dict(load_yaml(path), str(path), path.parent, runs)


def campaign_from_dict(data: Any, source: str, base: Path, runs: int | None = None,
                       ) -> CampaignSpec:
    """Validate a campaign mapping; ``base`` is the folder relative paths start from."""
    top = Section(data, source)
    name = top.string("name", Path(source).stem)
    description = top.string("description", "")
    mission_path = base / top.string("mission")
    if not mission_path.exists():
        raise top.error("mission", f"no such mission file: {mission_path}")
    if mission_path.suffix not in (".yaml", ".yml"):
        raise top.error("mission", "must be a YAML mission (it carries the sim: scenario)")
    mission_data = load_yaml(mission_path)
    nominal = mission_from_dict(mission_data, str(mission_path))
    airframe_name = str(mission_data.get("airframe", "default"))
    airframe_path = resolve_airframe_path(airframe_name)
    if airframe_path.parent != AIRFRAME_DIR:  # a file of the user's: any worker's cwd finds it
        airframe_name = str(airframe_path.resolve())
    mission_data = {**mission_data, "airframe": airframe_name}
    airframe_data = load_yaml(airframe_path)
    sim = SimConfig.from_mission(mission_path)
    if sim.faults.telemetry_freeze:
        raise top.error("mission", "sim.faults are not flown in a campaign (no link)")
    count = int(top.number("runs", 100, integer=True, minimum=1, maximum=MAX_RUNS))
    seed = int(top.number("seed", 0, integer=True, minimum=0))
    laws = _laws(top.section("laws", {nominal.controller.law: {}}), mission_data,
                 str(mission_path))
    params = _parameters(top.section("parameters", {}), sim)
    top.done()
    return CampaignSpec(name, description, source, str(mission_path), mission_data,
                        airframe_data, runs if runs is not None else count, seed, laws, params)


def _laws(sec: Section, mission_data: dict, mission_source: str) -> tuple[tuple[str, dict], ...]:
    if not sec.data:
        raise ConfigError(sec.source, sec.path, "must name at least one law")
    laws = []
    for name in list(sec.data):
        block = sec.raw(str(name))
        if block is None:
            block = {}
        if not isinstance(block, dict):
            raise sec.error(str(name), "must be a mapping of controller: keys")
        merged = {**mission_data,
                  "controller": _merged(mission_data.get("controller") or {}, block)}
        try:
            mission_from_dict(merged, mission_source)
        except ConfigError as exc:
            field = exc.field.removeprefix("controller").lstrip(".")
            raise sec.error(f"{name}.{field}" if field else str(name), exc.message) from None
        laws.append((str(name), dict(block)))
    return tuple(laws)


def _parameters(sec: Section, sim: SimConfig) -> tuple[Distribution, ...]:
    out = []
    for name in list(sec.data):
        key = str(name)
        if key not in PARAMETERS:
            raise sec.error(key, f"unknown parameter (known: {', '.join(PARAMETERS)})")
        p = PARAMETERS[key]
        if p.needs_effect and not getattr(sim.effects, p.needs_effect):
            raise sec.error(key, f"sim.effects.{p.needs_effect} is off in the mission")
        d = sec.section(key)
        kinds = [k for k in DISTRIBUTIONS if d.has(k)]
        if len(kinds) != 1:
            raise ConfigError(sec.source, d.path,
                              f"needs exactly one of {', '.join(DISTRIBUTIONS)}")
        kind = kinds[0]
        args = _arguments(d, kind, p.minimum, p.maximum)
        d.done()
        out.append(Distribution(key, kind, args))
    return tuple(out)


def _arguments(d: Section, kind: str, lo: float, hi: float) -> tuple[float, ...]:
    if kind == "value":
        return (d.number("value", minimum=_finite(lo), maximum=_finite(hi)),)
    if kind == "choice":
        values = d.sequence("choice")
        if not values:
            raise d.error("choice", "must list at least one value")
        return d.vector("choice", len(values), minimum=_finite(lo), maximum=_finite(hi))
    a, b = d.vector(kind, 2)
    if kind == "uniform":
        if not a <= b:
            raise d.error(kind, f"low {a} must be <= high {b}")
        d.vector(kind, 2, minimum=_finite(lo), maximum=_finite(hi))
    elif b < 0:
        raise d.error(kind, f"std {b} must be >= 0")
    return (a, b)


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None

