"""The plant's pure pieces on their own: RK4 step, ground contact, actuator lag, imports."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from sitl.actuator_dynamics import lag_slew_clip
from sitl.dynamics import external_loads, ground_contact, held_inputs, rk4_step

pytestmark = pytest.mark.unit

SITL = Path(__file__).resolve().parent.parent / "sitl"
NO_LOADS = (0.0,) * 9
MASS, IXX, IYY, IZZ = 2.0, 0.05, 0.08, 0.1
BODY = (0.0,) * 6 + (False, 1.0 / MASS, IXX, IYY, IZZ)  # no drag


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
    friction, lever = 0.5, 0.001  # a short lever: rates slowed, not stopped
    x = (1.0, 2.0, 0.01, 3.0, 4.0, 2.0, 1.0, 0.0, 0.0, 0.0, 0.4, -0.3, 0.2)
    g = ground_contact(x, friction, MASS, lever, IXX, IYY, IZZ)
    assert g[2] == 0.0 and g[5] == 0.0
    # horizontal speed 5 m/s loses friction * 2 m/s, direction kept
    assert math.hypot(g[3], g[4]) == pytest.approx(5.0 - friction * 2.0)
    assert g[3] / g[4] == pytest.approx(3.0 / 4.0)
    dw = friction * 2.0 * MASS * lever
    assert g[10:13] == pytest.approx((max(0.0, 0.4 - dw / IXX), -max(0.0, 0.3 - dw / IYY),
                                      max(0.0, 0.2 - dw / IZZ)))


def test_ground_contact_lets_a_rising_vehicle_go_without_friction() -> None:
    x = (0.0, 0.0, 0.0, 1.0, 0.0, -0.5, 1.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0)
    g = ground_contact(x, 0.8, MASS, 0.3, IXX, IYY, IZZ)
    assert g[3] == 1.0 and g[5] == -0.5 and g[10] == 0.1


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


def test_a_plant_on_the_compiled_step_flies_the_python_plant_to_1e_12(
        monkeypatch: pytest.MonkeyPatch) -> None:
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
                       initial=InitialState(position_m=(0.0, 0.0, -10.0)))
    plants = []
    for choice in ("off", "on"):
        monkeypatch.setenv(JIT_ENV, choice)
        plants.append(Plant(airframe, config, seed=2))
    python, compiled = plants
    assert compiled._rk4 is not python._rk4
    hover = airframe.weight / 2
    for k in range(50):
        wobble = 0.05 * math.sin(0.3 * k)
        cmd = ActuatorCommand((hover * (1 + wobble), hover * (1 - wobble)), (wobble, -wobble),
                              (wobble, wobble))
        for plant in plants:
            plant.set_command(cmd)
            plant.step(20)
    np.testing.assert_allclose(compiled._x, python._x, rtol=0, atol=1e-12)
    assert python._x[2] != -10.0  # it moved
