"""Loads on the vehicle by effect, formulated apart from the integrator to cross-check it.

:func:`wrench_by_effect` writes each load in numpy vector form from the thesis equations,
independently of the scalar hot path of :mod:`sitl.dynamics`: the rotor momentum rate is
omega_tilt x h (the axis turns with the duct) rather than the partial derivatives of the
thrust axis. The consistency tests compare the two, and the breakdown tells which effect
carries which share of the load.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.frames import thrust_vector_frd
from autopilot.types import Vec3
from autopilot.vehicle.airframe import Airframe
from sitl.actuator_dynamics import LoadInputs
from sitl.dynamics import SPIN
from sitl.plant_state import PlantState, rotation_matrix
from sitl.scenario import DragConfig, Effects

EFFECTS = ("thrust", "fan_drag", "gyroscopic", "reaction", "drag", "disturbance", "gravity")


@dataclass(frozen=True)
class Wrench:
    """Loads on the vehicle by effect, all in body FRD about the centre of mass.

    Keys: ``thrust``, ``fan_drag``, ``gyroscopic``, ``reaction``, ``drag``, ``disturbance``,
    ``gravity`` (a key is present with zeros when its effect is off). The rigid-body term
    omega x I omega is not a load and is not included.
    """

    force: dict[str, np.ndarray]  # N, body FRD
    torque: dict[str, np.ndarray]  # N m, body FRD

    @property
    def total_force(self) -> np.ndarray:
        """Sum of all forces [N], body FRD."""
        return np.sum(list(self.force.values()), axis=0)

    @property
    def total_torque(self) -> np.ndarray:
        """Sum of all torques [N m], body FRD."""
        return np.sum(list(self.torque.values()), axis=0)


def wrench_by_effect(airframe: Airframe, effects: Effects, drag: DragConfig | None,
                     s: PlantState, inputs: LoadInputs, wind_ned: Vec3,
                     disturbance: tuple[Vec3, Vec3]) -> Wrench:
    """Loads by effect in body FRD at a truth state.

    Parameters
    ----------
    airframe : Airframe
        Mass, inertias, pivots, fan drag and rotor/duct inertias.
    effects : Effects
        Which of the gyroscopic and reaction moments are on.
    drag : DragConfig or None
        Body drag coefficients; None when drag is off.
    s : PlantState
        Attitude, velocity and body rates.
    inputs : LoadInputs
        Actuator inputs at ``s`` (:meth:`sitl.actuator_dynamics.Actuators.inputs_at`).
    wind_ned : Vec3
        Wind [m/s], NED.
    disturbance : (torque, force)
        d as (body FRD torque [N m], NED force [N]).
    """
    af = airframe
    act, rate, acc, fan, dfan = inputs
    omega = np.asarray(s.rates, dtype=float)
    rot = rotation_matrix(s.quaternion)
    flip = np.array([1.0, -1.0, -1.0])  # thesis body axes -> FRD
    pivots = (flip * np.array([af.s, -af.l, af.h]), flip * np.array([af.s, af.l, af.h]))
    zero = np.zeros(3)
    force = dict.fromkeys(EFFECTS, zero)
    torque = dict(force)
    thrusts = [np.array(thrust_vector_frd(act[i], act[2 + i], act[4 + i])) for i in range(2)]
    force["thrust"] = thrusts[0] + thrusts[1]
    torque["thrust"] = np.cross(pivots[0], thrusts[0]) + np.cross(pivots[1], thrusts[1])
    torque["fan_drag"] = af.c * (thrusts[1] - thrusts[0])
    tilt_rates = []
    duct_rates = []
    for i in range(2):
        a = act[2 + i]
        da, db, dda, ddb = rate[2 + i], rate[4 + i], acc[i], acc[2 + i]
        # thesis axes: omega_d = a' y - b' R_y(a) x; R_y(a) x = [cos a, 0, -sin a]
        ex = np.array([math.cos(a), 0.0, -math.sin(a)])
        ey = np.array([0.0, 1.0, 0.0])
        w_d = da * ey - db * ex
        dw_d = dda * ey - ddb * ex - db * da * np.cross(ey, ex)
        tilt_rates.append(flip * w_d)
        duct_rates.append(flip * dw_d)
    if effects.gyroscopic:
        m = zero
        for i in range(2):
            axis = np.array(thrust_vector_frd(1.0, act[2 + i], act[4 + i]))
            h = af.rotor_inertia * SPIN[i] * fan[i] * axis
            dh = af.rotor_inertia * SPIN[i] * dfan[i] * axis + np.cross(tilt_rates[i], h)
            m = m - dh - np.cross(omega, h)
        torque["gyroscopic"] = m
    if effects.reaction:
        i_d = af.duct_inertia
        torque["reaction"] = sum((-i_d * (duct_rates[i] + np.cross(omega, tilt_rates[i]))
                                  for i in range(2)), zero)
    if drag is not None:
        u = rot.T @ (np.asarray(s.velocity, dtype=float) - np.asarray(wind_ned, dtype=float))
        force["drag"] = -(np.asarray(drag.linear_n_s_m) + np.asarray(drag.quadratic_n_s2_m2)
                          * np.abs(u)) * u
    d_torque, d_force = disturbance
    torque["disturbance"] = np.asarray(d_torque, dtype=float)
    force["disturbance"] = rot.T @ np.asarray(d_force, dtype=float)
    force["gravity"] = rot.T @ np.array([0.0, 0.0, af.mass * af.gravity])
    return Wrench(force=force, torque=torque)
