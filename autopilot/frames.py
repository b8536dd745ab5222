"""The one module that converts between the MAVLink frames and the thesis model frame.

MAVLink side: local NED, body FRD, ZYX Euler (roll, pitch, yaw), body rates (p, q, r).
Thesis side (3.19), (3.26): inertial x north, y west, z up; body x forward, y left, z up;
q = [phi, theta, psi, X, Y, Z]. The two differ by a 180 degree rotation about x, so
position (X, Y, Z) = (x, -y, -z), phi = roll, theta = -pitch, psi = -yaw and body rates
(wx, wy, wz) = (p, -q, -r). Every conversion is its own inverse. Nothing else flips signs.
"""

from __future__ import annotations

import math

from autopilot.types import Reference, Vec3, VehicleState

TWO_PI = 2.0 * math.pi


def flip(v: Vec3) -> Vec3:
    """NED <-> thesis inertial, FRD <-> thesis body, and the angle/rate sign convention."""
    return (v[0], -v[1], -v[2])


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(a + math.pi, TWO_PI)
    if a <= 0.0:
        a += TWO_PI
    return a - math.pi


def rotate_yaw(v: Vec3, yaw: float) -> Vec3:
    """A NED vector turned by ``yaw`` [rad] about down (clockwise seen from above): a mission
    frame whose north is at heading ``yaw`` to local NED."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def euler_rates_to_body_rates(euler: Vec3, euler_rates: Vec3) -> Vec3:
    """Body rates from ZYX Euler-angle rates, w = J(phi, theta) q_r' (thesis 3.18).

    Valid in either frame, as long as angles and rates are of the same frame.
    """
    sp, cp = math.sin(euler[0]), math.cos(euler[0])
    st, ct = math.sin(euler[1]), math.cos(euler[1])
    dphi, dth, dpsi = euler_rates
    return (dphi - st * dpsi, cp * dth + sp * ct * dpsi, -sp * dth + cp * ct * dpsi)


def body_rates_to_euler_rates(euler: Vec3, rates: Vec3) -> Vec3:
    """ZYX Euler-angle rates from body rates, q_r' = J^-1 w (singular at theta = +-90 deg)."""
    sp, cp = math.sin(euler[0]), math.cos(euler[0])
    ct = math.cos(euler[1])
    tt = math.tan(euler[1])
    p, q, r = rates
    return (p + (sp * q + cp * r) * tt, cp * q - sp * r, (sp * q + cp * r) / ct)


def state_to_thesis(state: VehicleState) -> tuple[list[float], list[float]]:
    """Generalized coordinates q and q' (thesis order) of a measured NED/FRD state."""
    euler = flip(state.attitude)
    rates_dot = body_rates_to_euler_rates(euler, flip(state.rates))
    pos = flip(state.position)
    vel = flip(state.velocity)
    return ([euler[0], euler[1], euler[2], pos[0], pos[1], pos[2]],
            [rates_dot[0], rates_dot[1], rates_dot[2], vel[0], vel[1], vel[2]])


def thesis_to_state(t: float, q: list[float], qdot: list[float]) -> VehicleState:
    """NED/FRD state of thesis generalized coordinates q, q'."""
    euler = (q[0], q[1], q[2])
    rates = euler_rates_to_body_rates(euler, (qdot[0], qdot[1], qdot[2]))
    return VehicleState(
        t=t,
        position=flip((q[3], q[4], q[5])),
        velocity=flip((qdot[3], qdot[4], qdot[5])),
        attitude=(wrap_angle(q[0]), wrap_angle(-q[1]), wrap_angle(-q[2])),
        rates=flip(rates),
    )


def reference_to_thesis(ref: Reference) -> tuple[list[float], list[float], list[float]]:
    """q_d, q_d', q_d'' (thesis order) of a NED reference."""
    a, da, dda = flip(ref.attitude), flip(ref.attitude_rate), flip(ref.attitude_acc)
    p, v, acc = flip(ref.position), flip(ref.velocity), flip(ref.acceleration)
    return ([a[0], a[1], a[2], p[0], p[1], p[2]],
            [da[0], da[1], da[2], v[0], v[1], v[2]],
            [dda[0], dda[1], dda[2], acc[0], acc[1], acc[2]])


def thesis_to_reference(qd: list[float], qd_dot: list[float], qd_ddot: list[float],
                        segment: int = 0) -> Reference:
    """NED reference of thesis q_d, q_d', q_d''."""
    return Reference(
        position=flip((qd[3], qd[4], qd[5])),
        velocity=flip((qd_dot[3], qd_dot[4], qd_dot[5])),
        acceleration=flip((qd_ddot[3], qd_ddot[4], qd_ddot[5])),
        attitude=flip((qd[0], qd[1], qd[2])),
        attitude_rate=flip((qd_dot[0], qd_dot[1], qd_dot[2])),
        attitude_acc=flip((qd_ddot[0], qd_ddot[1], qd_ddot[2])),
        segment=segment,
    )


def thrust_vector_frd(thrust: float, alpha: float, beta: float) -> Vec3:
    """Thrust vector of one duct in body FRD: thesis (3.32) rotated to FRD."""
    cb = math.cos(beta)
    return flip((thrust * math.sin(alpha) * cb, thrust * math.sin(beta),
                 thrust * math.cos(alpha) * cb))


def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) rotating body FRD to NED, of ZYX Euler angles."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def quaternion_to_euler(q: tuple[float, float, float, float]) -> Vec3:
    """ZYX Euler angles (roll, pitch, yaw) of a body-FRD-to-NED quaternion (w, x, y, z)."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sinp = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    pitch = math.asin(sinp)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)
