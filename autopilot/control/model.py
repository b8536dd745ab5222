"""The thesis control model of the dual-duct vehicle (thesis chapter 3), in the thesis frame.

Generalized coordinates q = [phi, theta, psi, X, Y, Z] (3.19), (3.26); inertial x north, y west,
z up; body x forward, y left, z up. The rigid body (3.24), (3.25), (3.49):

    M(q) q'' + C(q, q') q' + G = R_f N u + d(t)

with M = blockdiag(I_p J, m I_3), R_f = blockdiag(I_3, R^T) and the virtual input
u = [F1x, F2x, F1z, F2z, F1y, F2y] of (3.54)-(3.59). Hot-path functions use plain float math:
a 6-vector in numpy costs more in call overhead than the arithmetic itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from autopilot.types import Vec6
from autopilot.vehicle.airframe import Airframe, input_matrix

_NO_DISTURBANCE = (0.0,) * 6  # d of (3.49) when none is given


def rotation(phi: float, theta: float, psi: float) -> tuple[tuple[float, ...], ...]:
    """R(phi, theta, psi) of (3.5): inertial -> body, ZYX Euler angles (rows of the matrix)."""
    sp, cp = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    ss, cs = math.sin(psi), math.cos(psi)
    return ((ct * cs, ct * ss, -st),
            (sp * st * cs - cp * ss, sp * st * ss + cp * cs, sp * ct),
            (cp * st * cs + sp * ss, cp * st * ss - sp * cs, cp * ct))


def euler_matrix(phi: float, theta: float) -> np.ndarray:
    """J(phi, theta) of (3.18): body rates = J q_r'."""
    sp, cp = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cp, sp * ct], [0.0, -sp, cp * ct]])


def _min_eig_sym3(a00: float, a11: float, a22: float, a01: float, a02: float,
                  a12: float) -> float:
    """Smallest eigenvalue of a symmetric 3x3 matrix (trigonometric closed form)."""
    off = a01 * a01 + a02 * a02 + a12 * a12
    tr = (a00 + a11 + a22) / 3.0
    if off == 0.0:
        return min(a00, a11, a22)
    b00, b11, b22 = a00 - tr, a11 - tr, a22 - tr
    p = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off) / 6.0)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02))
    r = max(-1.0, min(1.0, det / (2.0 * p ** 3)))
    phi = math.acos(r) / 3.0
    return tr + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)


def _matvec6(rows: tuple[tuple[float, ...], ...], v: Vec6) -> Vec6:
    a, b, c, d, e, f = v
    return [r[0] * a + r[1] * b + r[2] * c + r[3] * d + r[4] * e + r[5] * f for r in rows]


class ControlModel:
    """M, C q', G, R_f and N of one airframe, with the law's inverse (4.23) and forward dynamics.

    Parameters
    ----------
    airframe : Airframe
        Mass, gravity, inertia and duct geometry.
    """

    def __init__(self, airframe: Airframe) -> None:
        self.airframe = airframe
        self.mass = airframe.mass
        self.g = airframe.gravity
        self.inertia = (airframe.ixx, airframe.iyy, airframe.izz)
        self.N = input_matrix(airframe)
        self.N_inv = np.linalg.inv(self.N)
        self._n = tuple(tuple(float(x) for x in row) for row in self.N)
        self._n_inv = tuple(tuple(float(x) for x in row) for row in self.N_inv)

    # --- matrices (numpy, for tests and the scalar law) ---------------------------------------
    def mass_matrix(self, q: Vec6) -> np.ndarray:
        """M(q) = blockdiag(I_p J(phi, theta), m I_3) (3.24)."""
        m = np.zeros((6, 6))
        m[:3, :3] = np.diag(self.inertia) @ euler_matrix(q[0], q[1])
        m[3:, 3:] = self.mass * np.eye(3)
        return m

    def rf(self, q: Vec6) -> np.ndarray:
        """R_f = blockdiag(I_3, R^T): body force to inertial axes (3.73)."""
        out = np.eye(6)
        out[3:, 3:] = np.array(rotation(q[0], q[1], q[2])).T
        return out

    def gravity_vector(self) -> Vec6:
        """G = [0, 0, 0, 0, 0, m g] (thesis z up)."""
        return [0.0, 0.0, 0.0, 0.0, 0.0, self.mass * self.g]

    def inv_mass_norm(self, q: Vec6) -> float:
        """Spectral norm ||M^-1(q)|| used by the scalar adaptive law (4.49), (4.51).

        ||M^-1|| = max(1 / sigma_min(I_p J), 1 / m); sigma_min^2 is the smallest eigenvalue
        of A = (I_p J)^T (I_p J), from the closed form for symmetric 3x3 matrices.
        """
        sp, cp = math.sin(q[0]), math.cos(q[0])
        st, ct = math.sin(q[1]), math.cos(q[1])
        ix, iy, iz = self.inertia
        # columns of I_p J (3.18)
        c0 = (ix, 0.0, 0.0)
        c1 = (0.0, iy * cp, -iz * sp)
        c2 = (-ix * st, iy * sp * ct, iz * cp * ct)
        a00, a11, a22 = (sum(x * x for x in c) for c in (c0, c1, c2))
        a01 = sum(x * y for x, y in zip(c0, c1, strict=True))
        a02 = sum(x * y for x, y in zip(c0, c2, strict=True))
        a12 = sum(x * y for x, y in zip(c1, c2, strict=True))
        return max(1.0 / math.sqrt(max(_min_eig_sym3(a00, a11, a22, a01, a02, a12), 1e-300)),
                   1.0 / self.mass)

    # --- hot path ----------------------------------------------------------------------------
    def coriolis(self, q: Vec6, qdot: Vec6) -> Vec6:
        """C(q, q') q' = [I_p J' q_r' + (J q_r') x (I_p J q_r'); 0] (3.25)."""
        wx, wy, wz, jdx, jdy, jdz = self._rates(q, qdot)
        ix, iy, iz = self.inertia
        hx, hy, hz = ix * wx, iy * wy, iz * wz
        return [ix * jdx + wy * hz - wz * hy,
                iy * jdy + wz * hx - wx * hz,
                iz * jdz + wx * hy - wy * hx,
                0.0, 0.0, 0.0]

    @staticmethod
    def _rates(q: Vec6, qdot: Vec6) -> tuple[float, float, float, float, float, float]:
        """Body rates w = J q_r' and J' q_r'."""
        sp, cp = math.sin(q[0]), math.cos(q[0])
        st, ct = math.sin(q[1]), math.cos(q[1])
        dphi, dth, dpsi = qdot[0], qdot[1], qdot[2]
        wx = dphi - st * dpsi
        wy = cp * dth + sp * ct * dpsi
        wz = -sp * dth + cp * ct * dpsi
        jdx = -ct * dth * dpsi
        jdy = -sp * dphi * dth + (cp * ct * dphi - sp * st * dth) * dpsi
        jdz = -cp * dphi * dth + (-sp * ct * dphi - cp * st * dth) * dpsi
        return wx, wy, wz, jdx, jdy, jdz

    def body_wrench(self, q: Vec6, qdot: Vec6, nu: Vec6) -> Vec6:
        """Body wrench [tau; F_body] = R_f^-1 (M nu + C q' + G) that realises q'' = nu (4.23)."""
        ix, iy, iz = self.inertia
        sp, cp = math.sin(q[0]), math.cos(q[0])
        st, ct = math.sin(q[1]), math.cos(q[1])
        wx, wy, wz, jdx, jdy, jdz = self._rates(q, qdot)
        ax = nu[0] - st * nu[2] + jdx  # body angular acceleration J nu_r + J' q_r'
        ay = cp * nu[1] + sp * ct * nu[2] + jdy
        az = -sp * nu[1] + cp * ct * nu[2] + jdz
        tx = ix * ax + (iz - iy) * wy * wz
        ty = iy * ay + (ix - iz) * wz * wx
        tz = iz * az + (iy - ix) * wx * wy
        m = self.mass
        fx, fy, fz = m * nu[3], m * nu[4], m * (nu[5] + self.g)
        r = rotation(q[0], q[1], q[2])
        return [tx, ty, tz,
                r[0][0] * fx + r[0][1] * fy + r[0][2] * fz,
                r[1][0] * fx + r[1][1] * fy + r[1][2] * fz,
                r[2][0] * fx + r[2][1] * fy + r[2][2] * fz]

    def wrench_to_input(self, wrench: Vec6) -> Vec6:
        """u = N^-1 [tau; F_body]."""
        return _matvec6(self._n_inv, wrench)

    def input_to_wrench(self, u: Vec6) -> Vec6:
        """[tau; F_body] = N u."""
        return _matvec6(self._n, u)

    def virtual_input(self, q: Vec6, qdot: Vec6, nu: Vec6) -> Vec6:
        """u = N^-1 R_f^-1 (M nu + C q' + G) (4.23)."""
        return self.wrench_to_input(self.body_wrench(q, qdot, nu))

    def accelerations(self, q: Vec6, qdot: Vec6, u: Vec6,
                      d: Sequence[float] | None = None) -> Vec6:
        """Forward dynamics q'' = M^-1 (R_f N u + d - C q' - G).

        ``d`` is the generalized disturbance: body torque (thesis axes) and inertial force.
        """
        w = self.input_to_wrench(u)
        if d is None:
            d = _NO_DISTURBANCE
        ix, iy, iz = self.inertia
        wx, wy, wz, jdx, jdy, jdz = self._rates(q, qdot)
        # body angular acceleration from Euler's equation, then q_r'' = J^-1 (w' - J' q_r')
        awx = (w[0] + d[0] - (iz - iy) * wy * wz) / ix - jdx
        awy = (w[1] + d[1] - (ix - iz) * wz * wx) / iy - jdy
        awz = (w[2] + d[2] - (iy - ix) * wx * wy) / iz - jdz
        sp, cp = math.sin(q[0]), math.cos(q[0])
        ct, tt = math.cos(q[1]), math.tan(q[1])
        r = rotation(q[0], q[1], q[2])
        fb = (w[3], w[4], w[5])
        m = self.mass
        return [awx + (sp * awy + cp * awz) * tt,
                cp * awy - sp * awz,
                (sp * awy + cp * awz) / ct,
                (r[0][0] * fb[0] + r[1][0] * fb[1] + r[2][0] * fb[2] + d[3]) / m,
                (r[0][1] * fb[0] + r[1][1] * fb[1] + r[2][1] * fb[2] + d[4]) / m,
                (r[0][2] * fb[0] + r[1][2] * fb[1] + r[2][2] * fb[2] + d[5]) / m - self.g]
