"""Waypoint missions from QGroundControl ``.plan`` and Mission Planner ``.waypoints`` files.

Only what a waypoint mission says is taken: take-off altitude, waypoint positions and yaw
(NAV_WAYPOINT param 4), land or return-to-launch at the end. Positions become local NED
relative to the plan's home (flat earth, :mod:`autopilot.geodesy`); altitudes in relative
frames are above home, in the global frame above mean sea level.
Transition times follow from the plan's hover speed with a minimum-jerk profile.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from autopilot.config import ConfigError
from autopilot.geodesy import geodetic_to_local_ned

NAV_WAYPOINT, NAV_RTL, NAV_LAND, NAV_TAKEOFF = 16, 20, 21, 22
FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT = 3, 6  # else AMSL (0, 5)
_RELATIVE_FRAMES = {FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT}
_MIN_TRANSITION_S = 3.0
_MIN_JERK_PEAK = 1.875  # peak / mean speed of a minimum-jerk move
DEFAULT_SPEED_M_S = 2.0


def _ned(home: tuple[float, float, float], lat: float, lon: float, alt: float,
         relative: bool) -> list[float]:
    """Local NED [m] about home; relative altitudes are already above home."""
    origin = (home[0], home[1], 0.0 if relative else home[2])
    return list(geodetic_to_local_ned(lat, lon, alt, origin))


def _items_to_mission(source: str, home: tuple[float, float, float],
                      items: list[tuple[int, int, list[float]]], speed: float) -> dict[str, Any]:
    """(command, frame, params[7]) items -> a mission mapping (see autopilot.mission)."""
    segments: list[dict[str, Any]] = []
    points: list[dict[str, Any]] = []
    yaw = 0.0
    last = [0.0, 0.0, 0.0]
    longest = 0.0
    for i, (command, frame, p) in enumerate(items):
        relative = frame in _RELATIVE_FRAMES
        if command == NAV_TAKEOFF:
            alt = p[6] if relative else p[6] - home[2]
            if not alt > 0:
                raise ConfigError(source, f"item {i}", "take-off altitude must be above home")
            segments.append({"takeoff": {"altitude_m": float(alt),
                                         "duration_s": max(_MIN_TRANSITION_S, alt / speed *
                                                           _MIN_JERK_PEAK)}})
            last = [0.0, 0.0, -float(alt)]
        elif command == NAV_WAYPOINT:
            if any(not math.isfinite(v) for v in p[4:7]):
                raise ConfigError(source, f"item {i}", "waypoint without a position")
            pos = _ned(home, p[4], p[5], p[6], relative)
            if p[3] is not None and math.isfinite(p[3]):
                yaw = math.remainder(p[3], 360.0)
            longest = max(longest, math.dist(pos, last))
            last = pos
            points.append({"position_m": pos, "attitude_deg": [0.0, 0.0, yaw]})
        elif command in (NAV_LAND, NAV_RTL):
            if command == NAV_RTL:
                points.append({"position_m": [0.0, 0.0, last[2]], "attitude_deg": [0.0, 0.0, yaw]})
                longest = max(longest, math.hypot(last[0], last[1]))
            break
        # other items (speed changes, camera, ...) do not move the vehicle: skipped
    if not segments:
        raise ConfigError(source, "items", "a waypoint mission needs a take-off item")
    if not points:
        raise ConfigError(source, "items", "no waypoints after the take-off")
    transition = max(_MIN_TRANSITION_S, longest / speed * _MIN_JERK_PEAK)
    segments.append({"waypoints": {"points": points, "transition_s": transition,
                                   "dwell_s": 1.0}})
    segments.append({"land": {"duration_s": max(_MIN_TRANSITION_S,
                                                -last[2] / speed * _MIN_JERK_PEAK)}})
    return {"name": Path(source).stem, "description": f"imported from {Path(source).name}",
            "segments": segments}


def load_plan(path: str | Path) -> dict[str, Any]:
    """A QGroundControl ``.plan`` (JSON) -> mission mapping."""
    source = str(path)
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        mission = data["mission"]
        lat, lon, alt = (float(x) for x in mission["plannedHomePosition"][:3])
        home = (lat, lon, alt)
        raw_items = mission["items"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(source, "", f"not a QGroundControl plan ({exc})") from None
    speed = float(mission.get("hoverSpeed") or DEFAULT_SPEED_M_S)
    items = []
    for i, item in enumerate(raw_items):
        if item.get("type") != "SimpleItem":
            raise ConfigError(source, f"mission.items[{i}]",
                              f"{item.get('complexItemType', 'complex item')} is not supported: "
                              "only simple waypoint items")
        params = [float("nan") if v is None else float(v) for v in item.get("params", [])]
        items.append((int(item["command"]), int(item.get("frame", 3)), (params + [0.0] * 7)[:7]))
    return _items_to_mission(source, home, items, min(speed, DEFAULT_SPEED_M_S))


def load_waypoints(path: str | Path) -> dict[str, Any]:
    """A Mission Planner ``.waypoints`` (QGC WPL 110) file -> mission mapping; item 0 is home."""
    source = str(path)
    try:
        lines = Path(path).read_text(encoding="utf-8").split("\n")
    except OSError as exc:
        raise ConfigError(source, "", f"cannot read file ({exc.strerror})") from None
    if not lines or not lines[0].startswith("QGC WPL 110"):
        raise ConfigError(source, "line 1", "must be 'QGC WPL 110'")
    rows = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cols = line.split("\t")
        if len(cols) < 12:
            raise ConfigError(source, f"line {n}", "expected 12 tab-separated columns")
        try:
            rows.append((int(cols[3]), int(cols[2]), [float(c) for c in cols[4:11]]))
        except (IndexError, ValueError):
            raise ConfigError(source, f"line {n}", "expected 12 tab-separated columns") from None
    if not rows:
        raise ConfigError(source, "line 2", "no home item")
    lat, lon, alt = rows[0][2][4:7]
    home = (lat, lon, alt)
    return _items_to_mission(source, home, rows[1:], DEFAULT_SPEED_M_S)
