"""The plant's pure pieces on their own: RK4 step, ground contact, actuator lag, imports."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from processes import ROOT
from property_budget import examples

from autopilot.frames import euler_to_quaternion
from sitl.actuator_dynamics import lag_slew_clip
from sitl.dynamics import external_loads, ground_contact, held_inputs, rk4_step

pytestmark = pytest.mark.unit

SITL = ROOT / "sitl"
NO_LOADS = (0.0,) * 9
MASS, IXX, IYY, IZZ = 2.0, 0.05, 0.08, 0.1
BODY = (0.0,) * 6 + (False, 1.0 / MASS, IXX, IYY, IZZ)  # no drag
GEAR, SETTLE, FLAT = 0.3, 0.1, (0.0, 0.0, 1.0)  # m, s, body z axis NED at rest
DT = 1e-3  # s


def inputs(loads: tuple[float, ...] = NO_LOADS, gravity: float = 9.8) -> tuple[float, ...]:
    ext = external_loads((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0 / MASS, gravity)
    return held_inputs(loads, ext, (0.0, 0.0, 0.0), BODY)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def test_rk4_step_integrates_a_throw_exactly() -> None:
    rng = np.random.default_rng(7)
    v0 = rng.normal(size=3)
    x = (0.0, 0.0, -10.0, *v0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    dt, n = 1e-3, 500
    for _ in range(n):
        x = rk4_step(x, inputs(), dt)
    t = n * dt
    np.testing.assert_allclose(x[0:3], [v0[0] * t, v0[1] * t, -10.0 + v0[2] * t + 4.9 * t * t],
                               atol=1e-12)
    np.testing.assert_allclose(x[3:6], [v0[0], v0[1], v0[2] + 9.8 * t], atol=1e-12)


def test_rk4_step_turns_the_quaternion_by_a_steady_principal_spin() -> None:
    # spin about the body z axis alone: Euler's equations keep omega constant
    w = 1.3
    x = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, w)
    dt, n = 1e-3, 1000
    for _ in range(n):
        x = rk4_step(x, inputs(gravity=0.0), dt)
    half = 0.5 * w * n * dt
    expected = quat_mul(np.array([1.0, 0.0, 0.0, 0.0]),
                        np.array([math.cos(half), 0.0, 0.0, math.sin(half)]))
    np.testing.assert_allclose(x[6:10], expected, atol=1e-12)
    assert x[12] == pytest.approx(w, abs=1e-15)


def test_rk4_step_applies_the_stored_momentum_as_a_gyroscopic_moment() -> None:
    # I w' = M - w x (I w + h): momentum h along body x and a yaw rate r pitch the body,
    # Iyy q' = -r hx
    hx, r = 0.02, 0.5
    loads = (0.0,) * 6 + (hx, 0.0, 0.0)
    x = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, r)
    dt = 1e-4
    x1 = rk4_step(x, inputs(loads, gravity=0.0), dt)
    assert (x1[11] - x[11]) / dt == pytest.approx(-r * hx / IYY, rel=1e-3)


def test_ground_contact_stops_the_fall_and_bounds_friction_by_the_impulse() -> None:
    friction, lever, gear = 0.5, 0.001, 0.002  # short levers: rates slowed, not stopped
    x = (1.0, 2.0, 0.01, 3.0, 4.0, 2.0, 1.0, 0.0, 0.0, 0.0, 0.4, -0.3, 0.2)
    g = ground_contact(x, friction, MASS, lever, IXX, IYY, IZZ, gear, SETTLE, FLAT)
    assert g[2] == 0.0 and g[5] == 0.0
    # horizontal speed 5 m/s loses friction * 2 m/s, direction kept
    assert math.hypot(g[3], g[4]) == pytest.approx(5.0 - friction * 2.0)
    assert g[3] / g[4] == pytest.approx(3.0 / 4.0)
    # level: the gear stops roll and pitch with the normal impulse m j times its half-width,
    # yaw keeps Coulomb friction
    support, dw = 2.0 * MASS * gear, friction * 2.0 * MASS * lever
    assert g[10:13] == pytest.approx((max(0.0, 0.4 - support / IXX),
                                      -max(0.0, 0.3 - support / IYY),
                                      max(0.0, 0.2 - dw / IZZ)))


def test_ground_contact_lets_a_rising_vehicle_go_without_friction() -> None:
    x = (0.0, 0.0, 0.0, 1.0, 0.0, -0.5, 1.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0)
    g = ground_contact(x, 0.8, MASS, 0.3, IXX, IYY, IZZ, GEAR, SETTLE, FLAT)
    assert g[3] == 1.0 and g[5] == -0.5 and g[10] == 0.1


def tilt(x: tuple[float, ...]) -> float:
    """Angle [rad] between the body z axis and NED down."""
    qx, qy = x[7], x[8]
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy))))


def rest_on_the_ground(roll: float, pitch: float, thrust: float, moment: float = 0.0,
                       seconds: float = 1.0) -> list[tuple[float, ...]]:
    """Every state of a vehicle set down tilted on flat ground, thrust [N] along body -z and a
    body pitch moment [N m] held, RK4 then the ground each step."""
    k = inputs((0.0, 0.0, -thrust, 0.0, moment, 0.0) + (0.0,) * 3)
    x: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                            *euler_to_quaternion(roll, pitch, 0.3), 0.5, -0.4, 0.1)
    states = []
    for _ in range(round(seconds / DT)):
        x = rk4_step(x, k, DT)
        if x[2] >= 0.0:
            x = ground_contact(x, 0.5, MASS, 0.3, IXX, IYY, IZZ, GEAR, SETTLE, FLAT)
        states.append(x)
    return states


@pytest.mark.parametrize("thrust_of_weight", [0.0, 0.5])
def test_a_tilted_vehicle_on_its_gear_falls_level_and_stops_there(
        thrust_of_weight: float) -> None:
    states = rest_on_the_ground(math.radians(20.0), math.radians(-10.0),
                                thrust_of_weight * MASS * 9.8)
    tilts = [tilt(x) for x in states]
    # ten settling times (1 s): level to within 0.01 deg and at rest
    assert math.degrees(tilts[-1]) < 0.01
    assert max(abs(w) for w in states[-1][10:12]) < 1e-3
    # without ringing, once the feet have taken the initial rates out (m g dt w per step)
    late = tilts[10:]
    assert all(b <= a + 1e-9 for a, b in zip(late, late[1:], strict=False))
    assert all(x[2] == 0.0 for x in states)


def test_thrust_near_the_weight_leaves_the_gear_little_to_hold_a_moment_with() -> None:
    # 0.5 N m of pitch moment: the gear holds it with half the weight on the feet (support
    # N w = 2.9 N m), and tips with 1 % of it (0.06 N m) until the lifted side carries enough
    moment, weight = 0.5, MASS * 9.8
    held = rest_on_the_ground(0.0, 0.0, 0.5 * weight, moment)
    tipped = rest_on_the_ground(0.0, 0.0, 0.99 * weight, moment)
    assert max(math.degrees(tilt(x)) for x in held[100:]) < 0.1
    assert math.degrees(tilt(tipped[-1])) > 10.0


unit = st.floats(-1.0, 1.0)


@settings(max_examples=examples(300), deadline=None)
@given(q=st.tuples(unit, unit, unit, unit).filter(lambda v: sum(c * c for c in v) > 0.01),
       rates=st.tuples(*(st.floats(-20.0, 20.0),) * 3), vz=st.floats(-1.0, 3.0),
       gear=st.floats(0.01, 1.0), inertia=st.tuples(*(st.floats(0.01, 1.0),) * 3),
       slope=st.floats(0.0, 0.5))
def test_the_gear_never_gives_more_than_the_normal_impulse_times_its_half_width(
        q: tuple[float, ...], rates: tuple[float, ...], vz: float, gear: float,
        inertia: tuple[float, ...], slope: float) -> None:
    n = math.sqrt(sum(c * c for c in q))
    qw, qx, qy, qz = (c / n for c in q)
    rest = (math.sin(slope), 0.0, math.cos(slope))
    body_z = (2.0 * (qx * qz + qw * qy), 2.0 * (qy * qz - qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy))
    assume(sum(a * b for a, b in zip(body_z, rest, strict=True)) > 0.0)  # standing on its feet
    x = (0.0, 0.0, 0.0, 0.0, 0.0, vz, qw, qx, qy, qz, *rates)
    g = ground_contact(x, 0.5, MASS, 0.3, *inertia, gear, SETTLE, rest)
    support = MASS * max(vz, 0.0) * gear  # N s m
    for axis in (0, 1):
        rounding = 1e-12 * inertia[axis] * (1.0 + abs(x[10 + axis]))  # of p + dp - p
        assert abs(inertia[axis] * (g[10 + axis] - x[10 + axis])) <= support + rounding
    # yaw: Coulomb friction alone, never a speed-up
    assert abs(g[12]) <= abs(x[12]) and g[12] * x[12] >= 0.0


def test_lag_slew_clip_follows_the_exact_lag_then_the_slew_and_range_limits() -> None:
    decay = math.exp(-0.001 / 0.05)
    x = [0.0]
    for _ in range(100):
        x = lag_slew_clip(x, [1.0], [-2.0], [2.0], [math.inf], [decay])
    assert x[0] == pytest.approx(1.0 - decay ** 100, rel=1e-12)
    slewed = lag_slew_clip([0.0, 0.0], [1.0, -1.0], [-2.0, -2.0], [2.0, 2.0], [0.01, 0.01],
                           [0.0, 0.0])
    assert slewed == [0.01, -0.01]
    clipped = lag_slew_clip([1.9], [5.0], [-2.0], [2.0], [1.0], [0.0])
    assert clipped == [2.0]


def imports_of(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


@pytest.mark.parametrize("module", ["plant_state", "dynamics", "actuator_dynamics", "wrench",
                                    "sensors", "environment"])
def test_the_plant_parts_do_not_import_the_plant(module: str) -> None:
    assert "sitl.plant" not in imports_of(SITL / f"{module}.py")


# --- the optional JIT (sitl.jit) ----------------------------------------------------------------

def test_the_integrator_is_pure_python_unless_the_jit_is_asked_for() -> None:
    from sitl.jit import JIT_ENV, integrator

    assert integrator({}) is rk4_step
    assert integrator({JIT_ENV: "off"}) is rk4_step
    with pytest.raises(ValueError, match="DUALDUCT_JIT='fast'"):
        integrator({JIT_ENV: "fast"})


def test_the_compiled_step_matches_the_python_step_to_1e_12() -> None:
    pytest.importorskip("numba", reason="the fast extra (numba) is not installed")
    from sitl.jit import compiled_rk4_step

    step = compiled_rk4_step()
    assert step is not None
    rng = np.random.default_rng(3)
    worst = 0.0
    for drag in (False, True):
        for _ in range(200):
            q = rng.normal(size=4)
            q /= np.linalg.norm(q)
            x = tuple(rng.normal(size=6).tolist()) + tuple(q.tolist()) + tuple(
                rng.normal(size=3).tolist())
            body = tuple(rng.uniform(0.0, 0.5, 6).tolist()) + (
                drag, 1.0 / MASS, IXX, IYY, IZZ)
            ext = external_loads(tuple(rng.normal(size=3).tolist()),
                                 tuple(rng.normal(size=3).tolist()), 1.0 / MASS, 9.8)
            k = held_inputs(tuple(rng.normal(size=9).tolist()), ext,
                            tuple(rng.normal(size=3).tolist()), body)
            for _ in range(5):  # a few steps on: errors would compound
                a, b = rk4_step(x, k, 0.001), step(x, k, 0.001)
                worst = max(worst, max(abs(u - v) for u, v in zip(a, b, strict=True)))
                x = a
    assert worst <= 1e-12


@pytest.mark.parametrize("altitude, thrust_of_weight", [(10.0, 1.0), (0.05, 0.4)])
def test_a_plant_on_the_compiled_step_flies_the_python_plant_to_1e_12(
        monkeypatch: pytest.MonkeyPatch, altitude: float, thrust_of_weight: float) -> None:
    # in the air, and set down tilted onto its gear (the contact is Python in both plants)
    pytest.importorskip("numba", reason="the fast extra (numba) is not installed")
    from autopilot.types import ActuatorCommand
    from autopilot.vehicle.airframe import load_airframe
    from sitl.jit import JIT_ENV
    from sitl.plant import Plant
    from sitl.scenario import DisturbanceConfig, InitialState, SimConfig, WindConfig

    airframe = load_airframe("default")
    config = SimConfig(wind=WindConfig(mean_m_s=(3.0, 1.0, 0.0)),
                       disturbance=DisturbanceConfig(torque_n_m=(0.2, 0.2, 0.2),
                                                     force_n=(5.0, 5.0, 5.0)),
                       initial=InitialState(position_m=(0.0, 0.0, -altitude),
                                            attitude_rad=(0.2, -0.1, 0.0)))
    plants = []
    for choice in ("off", "on"):
        monkeypatch.setenv(JIT_ENV, choice)
        plants.append(Plant(airframe, config, seed=2))
    python, compiled = plants
    assert compiled._rk4 is not python._rk4
    hover = thrust_of_weight * airframe.weight / 2
    landed = False
    for k in range(50):
        wobble = 0.05 * math.sin(0.3 * k)
        cmd = ActuatorCommand((hover * (1 + wobble), hover * (1 - wobble)), (wobble, -wobble),
                              (wobble, wobble))
        for plant in plants:
            plant.set_command(cmd)
            plant.step(20)
        landed = landed or python.on_ground
    np.testing.assert_allclose(compiled._x, python._x, rtol=0, atol=1e-12)
    assert python._x[2] != -altitude  # it moved
    assert landed == (thrust_of_weight < 1.0)
