"""The plant's right-hand side and its integrator, as pure functions of floats and tuples.

One physics step is, in order:

1. :func:`actuator_loads` -- body force, body moments and stored angular momentum of the two
   ducts from the actuator states held over the step (thrust through the pivots, fan drag,
   gyroscopic and duct reaction moments);
2. :func:`external_loads` -- the disturbance torque and the NED specific force of gravity and
   the disturbance force;
3. :func:`held_inputs` -- both packed, with the wind and the body constants, into the one
   tuple ``k`` that :func:`rigid_body_derivative` holds over the step;
4. :func:`rk4_step` -- classic RK4 of :func:`rigid_body_derivative` (drag on the
   air-relative velocity, Newton in NED, Euler's equations with the stored momentum,
   quaternion kinematics), quaternion renormalised;
5. :func:`ground_contact` -- the ground as a constraint after the step, the vehicle standing
   on its landing gear.

The rigid-body state is the 13-tuple (x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r): position
[m] and velocity [m/s] NED, the quaternion rotating FRD to NED, body rates [rad/s] FRD.
The functions use only float arithmetic, :mod:`math` and tuples, with no objects: small numpy
arrays cost about 1 us per operation, and a JIT such as numba can compile these same sources.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

SPIN = (1.0, -1.0)  # spin direction of each rotor along its thrust axis (3.46)


def actuator_loads(geo: tuple[float, ...], act: Sequence[float], rate: Sequence[float],
                   acc: tuple[float, ...], fan: tuple[float, float],
                   dfan: tuple[float, float], gyroscopic: bool,
                   reaction: bool) -> tuple[float, ...]:
    """Body force, body torque and stored angular momentum from the actuator states.

    Parameters
    ----------
    geo : tuple
        (L1x, L1y, L1z, L2x, L2y, L2z, c, I_r, I_d), pivots in FRD [m].
    act : sequence of float
        [T1, T2, alpha1, alpha2, beta1, beta2] [N, rad].
    rate : sequence of float
        Their time derivatives [N/s, rad/s].
    acc : tuple
        (alpha1'', alpha2'', beta1'', beta2'') [rad/s^2].
    fan, dfan : tuple
        Fan speeds [rad/s] and their derivatives [rad/s^2].
    gyroscopic, reaction : bool
        Include the rotor gyroscopic moments (3.35)-(3.42) and the duct reaction moments
        (3.43).

    Returns
    -------
    tuple
        (Fx, Fy, Fz, Mx, My, Mz, hx, hy, hz): force [N] and the moments that do not depend on
        the body rates [N m], body FRD, and the momentum h [N m s] whose -omega x h the
        rigid-body derivative adds.
    """
    l1x, l1y, l1z, l2x, l2y, l2z, c, i_r, i_d = geo
    t1, t2, a1, a2, b1, b2 = act
    sa1, ca1, sb1, cb1 = math.sin(a1), math.cos(a1), math.sin(b1), math.cos(b1)
    sa2, ca2, sb2, cb2 = math.sin(a2), math.cos(a2), math.sin(b2), math.cos(b2)
    # thrust axes (3.32) in FRD: thesis [sa cb, sb, ca cb] with y, z flipped
    e1x, e1y, e1z = sa1 * cb1, -sb1, -ca1 * cb1
    e2x, e2y, e2z = sa2 * cb2, -sb2, -ca2 * cb2
    f1x, f1y, f1z = t1 * e1x, t1 * e1y, t1 * e1z
    f2x, f2y, f2z = t2 * e2x, t2 * e2y, t2 * e2z
    # moments of the thrusts about the CoM, L_i x F_i (3.44), and fan drag -c F1 + c F2 (3.46)
    mx = l1y * f1z - l1z * f1y + l2y * f2z - l2z * f2y + c * (f2x - f1x)
    my = l1z * f1x - l1x * f1z + l2z * f2x - l2x * f2z + c * (f2y - f1y)
    mz = l1x * f1y - l1y * f1x + l2x * f2y - l2y * f2x + c * (f2z - f1z)
    hx = hy = hz = 0.0
    if gyroscopic:
        da1, da2, db1, db2 = rate[2], rate[3], rate[4], rate[5]
        w1, w2 = fan
        # axis rates a' = da/dalpha alpha' + da/dbeta beta', FRD
        d1x = ca1 * cb1 * da1 - sa1 * sb1 * db1
        d1y = -cb1 * db1
        d1z = sa1 * cb1 * da1 + ca1 * sb1 * db1
        d2x = ca2 * cb2 * da2 - sa2 * sb2 * db2
        d2y = -cb2 * db2
        d2z = sa2 * cb2 * da2 + ca2 * sb2 * db2
        k1, k2 = i_r * SPIN[0], i_r * SPIN[1]
        # h_i = I_r sigma_i w_i a_i (3.35); moment -(dh_i/dt) (3.36)-(3.41)
        mx -= k1 * (dfan[0] * e1x + w1 * d1x) + k2 * (dfan[1] * e2x + w2 * d2x)
        my -= k1 * (dfan[0] * e1y + w1 * d1y) + k2 * (dfan[1] * e2y + w2 * d2y)
        mz -= k1 * (dfan[0] * e1z + w1 * d1z) + k2 * (dfan[1] * e2z + w2 * d2z)
        hx = k1 * w1 * e1x + k2 * w2 * e2x
        hy = k1 * w1 * e1y + k2 * w2 * e2y
        hz = k1 * w1 * e1z + k2 * w2 * e2z
    if reaction and i_d > 0.0:
        da1, da2, db1, db2 = rate[2], rate[3], rate[4], rate[5]
        dda1, dda2, ddb1, ddb2 = acc
        # duct angular velocity relative to the body, FRD: [-b' ca, -a', -b' sa]
        mx -= i_d * (-ddb1 * ca1 + da1 * db1 * sa1 - ddb2 * ca2 + da2 * db2 * sa2)
        my -= i_d * (-dda1 - dda2)
        mz -= i_d * (-ddb1 * sa1 - da1 * db1 * ca1 - ddb2 * sa2 - da2 * db2 * ca2)
        hx += i_d * (-db1 * ca1 - db2 * ca2)
        hy += i_d * (-da1 - da2)
        hz += i_d * (-db1 * sa1 - db2 * sa2)
    return (f1x + f2x, f1y + f2y, f1z + f2z, mx, my, mz, hx, hy, hz)


def external_loads(torque: tuple[float, float, float], force: tuple[float, float, float],
                   inv_mass: float, gravity: float) -> tuple[float, ...]:
    """Disturbance torque and NED specific force of gravity and disturbance.

    Parameters
    ----------
    torque : (float, float, float)
        Disturbance torque [N m], body FRD.
    force : (float, float, float)
        Disturbance force [N], NED.
    inv_mass : float
        1 / m [1/kg].
    gravity : float
        g [m/s^2], along NED down.

    Returns
    -------
    tuple
        (Mx, My, Mz, gx, gy, gz): torque [N m] FRD and specific force [m/s^2] NED.
    """
    tx, ty, tz = torque
    fx, fy, fz = force
    return (tx, ty, tz, fx * inv_mass, fy * inv_mass, fz * inv_mass + gravity)


def held_inputs(loads: tuple[float, ...], external: tuple[float, ...],
                wind: tuple[float, float, float], body: tuple[float, ...]) -> tuple[float, ...]:
    """The tuple ``k`` that :func:`rigid_body_derivative` holds over one step.

    Parameters
    ----------
    loads : tuple
        :func:`actuator_loads` of the step.
    external : tuple
        :func:`external_loads` of the step.
    wind : (float, float, float)
        Wind [m/s], NED.
    body : tuple
        (k_lin x3 [N s/m], k_quad x3 [N s^2/m^2], drag on, 1/m [1/kg], Ixx, Iyy, Izz
        [kg m^2]).
    """
    fbx, fby, fbz, mx, my, mz, hx, hy, hz = loads
    return (fbx, fby, fbz, mx + external[0], my + external[1], mz + external[2], hx, hy, hz,
            external[3], external[4], external[5], wind[0], wind[1], wind[2]) + body


def rigid_body_derivative(k: tuple[float, ...], vx: float, vy: float, vz: float, qw: float,
                          qx: float, qy: float, qz: float, p: float, q: float,
                          r: float) -> tuple[float, ...]:
    """Rigid-body derivative: NED acceleration, quaternion rate, body angular acceleration.

    Parameters
    ----------
    k : tuple
        The inputs held over the step, see :func:`held_inputs`: (Fx, Fy, Fz, Mx, My, Mz, hx,
        hy, hz) body FRD, the NED specific force of gravity and disturbance (3), the wind NED
        (3), drag coefficients (6), a drag flag, 1/m, Ixx, Iyy, Izz.
    vx, vy, vz : float
        Velocity [m/s], NED.
    qw, qx, qy, qz : float
        Attitude quaternion, FRD -> NED.
    p, q, r : float
        Body rates [rad/s], FRD.

    Returns
    -------
    tuple
        (ax, ay, az, qw', qx', qy', qz', p', q', r'): [m/s^2] NED, [1/s], [rad/s^2] FRD.
    """
    (fx, fy, fz, mx, my, mz, hx, hy, hz, gx, gy, gz, wx, wy, wz,
     kl0, kl1, kl2, kq0, kq1, kq2, drag, inv_m, ixx, iyy, izz) = k
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r01 = 2.0 * (qx * qy - qw * qz)
    r02 = 2.0 * (qx * qz + qw * qy)
    r10 = 2.0 * (qx * qy + qw * qz)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r12 = 2.0 * (qy * qz - qw * qx)
    r20 = 2.0 * (qx * qz - qw * qy)
    r21 = 2.0 * (qy * qz + qw * qx)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    if drag:
        ux, uy, uz = vx - wx, vy - wy, vz - wz
        bx = r00 * ux + r10 * uy + r20 * uz  # air-relative velocity in FRD, R^T u
        by = r01 * ux + r11 * uy + r21 * uz
        bz = r02 * ux + r12 * uy + r22 * uz
        fx -= (kl0 + kq0 * abs(bx)) * bx
        fy -= (kl1 + kq1 * abs(by)) * by
        fz -= (kl2 + kq2 * abs(bz)) * bz
    # Newton in NED: m v' = R F_body + F_dist + m g e_z
    ax = (r00 * fx + r01 * fy + r02 * fz) * inv_m + gx
    ay = (r10 * fx + r11 * fy + r12 * fz) * inv_m + gy
    az = (r20 * fx + r21 * fy + r22 * fz) * inv_m + gz
    # Euler with stored rotor/duct momentum: I w' = M - w x (I w + h)
    lx, ly, lz = ixx * p + hx, iyy * q + hy, izz * r + hz
    dp = (mx - (q * lz - r * ly)) / ixx
    dq = (my - (r * lx - p * lz)) / iyy
    dr = (mz - (p * ly - q * lx)) / izz
    # q' = 1/2 q (x) (0, w)
    dqw = -0.5 * (qx * p + qy * q + qz * r)
    dqx = 0.5 * (qw * p + qy * r - qz * q)
    dqy = 0.5 * (qw * q + qz * p - qx * r)
    dqz = 0.5 * (qw * r + qx * q - qy * p)
    return (ax, ay, az, dqw, dqx, dqy, dqz, dp, dq, dr)


def rk4_step(x: Sequence[float], k: tuple[float, ...], dt: float) -> tuple[float, ...]:
    """One classic RK4 step of :func:`rigid_body_derivative`, quaternion renormalised.

    Parameters
    ----------
    x : sequence of float
        Rigid-body state, the 13-tuple of the module docstring.
    k : tuple
        Inputs held over the step (:func:`held_inputs`).
    dt : float
        Step [s].

    Returns
    -------
    tuple
        The state after ``dt``, same layout as ``x``.
    """
    h = 0.5 * dt
    f = rigid_body_derivative
    px, py, pz, vx, vy, vz, qw, qx, qy, qz, p, q, r = x
    k1 = f(k, vx, vy, vz, qw, qx, qy, qz, p, q, r)
    v2 = (vx + h * k1[0], vy + h * k1[1], vz + h * k1[2])
    k2 = f(k, *v2, qw + h * k1[3], qx + h * k1[4], qy + h * k1[5], qz + h * k1[6],
           p + h * k1[7], q + h * k1[8], r + h * k1[9])
    v3 = (vx + h * k2[0], vy + h * k2[1], vz + h * k2[2])
    k3 = f(k, *v3, qw + h * k2[3], qx + h * k2[4], qy + h * k2[5], qz + h * k2[6],
           p + h * k2[7], q + h * k2[8], r + h * k2[9])
    v4 = (vx + dt * k3[0], vy + dt * k3[1], vz + dt * k3[2])
    k4 = f(k, *v4, qw + dt * k3[3], qx + dt * k3[4], qy + dt * k3[5], qz + dt * k3[6],
           p + dt * k3[7], q + dt * k3[8], r + dt * k3[9])
    s = dt / 6.0
    px += s * (vx + 2.0 * (v2[0] + v3[0]) + v4[0])
    py += s * (vy + 2.0 * (v2[1] + v3[1]) + v4[1])
    pz += s * (vz + 2.0 * (v2[2] + v3[2]) + v4[2])
    vx += s * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
    vy += s * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
    vz += s * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
    qw += s * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
    qx += s * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
    qy += s * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5])
    qz += s * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6])
    p += s * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7])
    q += s * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8])
    r += s * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9])
    n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return (px, py, pz, vx, vy, vz, qw * n, qx * n, qy * n, qz * n, p, q, r)


def ground_contact(x: Sequence[float], friction: float, mass: float, lever: float, ixx: float,
                   iyy: float, izz: float, gear: float, settle: float,
                   rest: tuple[float, float, float]) -> tuple[float, ...]:
    """Project a state at or below the ground (z >= 0 NED) onto it, standing on its gear.

    The contact is inelastic: the ground removes the downward velocity. That removed velocity
    j is the normal impulse per unit mass of the step: in resting contact it is what gravity
    less the thrust's vertical part added over the step (N = m j / dt), and it is zero when
    the thrust carries the weight. The normal impulse m j bounds, per step:

    * Coulomb friction on sliding (velocity change at most ``friction`` j) and on yaw
      (angular impulse at most ``friction`` m j ``lever``);
    * the landing gear's angular impulse on roll and pitch. The feet stand at the corners of
      a square of half-width ``gear`` in the body x-y plane, so the ground's moment about each
      body axis x and y is at most N ``gear`` (all of N on one side). The gear drives the body
      z axis to ``rest`` (level on flat ground) inelastically: it sets the roll and pitch rates
      to those that turn the body z axis onto ``rest`` along the shortest arc at the tilt
      angle / ``settle`` (so the tilt decays as exp(-t / settle), without overshoot while the
      step is shorter than ``settle``), each rate change bounded by m j ``gear`` / I. A
      moment beyond N ``gear`` (thrust near the weight, a push) tips the vehicle or lifts a
      side instead. With the body z axis pointing out of the ground (on its side or back) the
      feet are in the air: roll and pitch then get the Coulomb friction of yaw.

    There is no spring and no tipping-over angle: the vehicle is a rigid body whose centre of
    mass stays at z = 0 while it rests.

    Parameters
    ----------
    x : sequence of float
        Rigid-body state with ``x[2] >= 0``, the 13-tuple of the module docstring.
    friction : float
        Coulomb friction coefficient [-].
    mass : float
        m [kg].
    lever : float
        Lever arm of the rotational friction [m].
    ixx, iyy, izz : float
        Body inertias [kg m^2].
    gear : float
        Half-width of the gear's support square [m].
    settle : float
        Time constant of the levelling [s], longer than the step.
    rest : (float, float, float)
        Unit vector NED the body z axis takes at rest: (0, 0, 1) on flat ground, the ground's
        downward normal on a slope.

    Returns
    -------
    tuple
        The state on the ground, same layout as ``x``.
    """
    px, py, _, vx, vy, vz, qw, qx, qy, qz, p, q, r = x
    j = vz if vz > 0.0 else 0.0
    vz = min(vz, 0.0)
    dv = friction * j
    speed = math.hypot(vx, vy)
    scale = max(0.0, 1.0 - dv / speed) if speed > 0.0 else 0.0
    dw = dv * mass * lever
    r = math.copysign(max(0.0, abs(r) - dw / izz), r)
    # body z axis in NED, the third column of R (FRD -> NED)
    zx = 2.0 * (qx * qz + qw * qy)
    zy = 2.0 * (qy * qz - qw * qx)
    zz = 1.0 - 2.0 * (qx * qx + qy * qy)
    nx, ny, nz = rest
    if zx * nx + zy * ny + zz * nz <= 0.0:  # feet in the air: friction alone
        p = math.copysign(max(0.0, abs(p) - dw / ixx), p)
        q = math.copysign(max(0.0, abs(q) - dw / iyy), q)
        return (px, py, 0.0, vx * scale, vy * scale, vz, qw, qx, qy, qz, p, q, r)
    # axis z x n turns z onto n; scaled so that its length is tilt / settle
    ex, ey, ez = zy * nz - zz * ny, zz * nx - zx * nz, zx * ny - zy * nx
    sin_tilt = math.sqrt(ex * ex + ey * ey + ez * ez)
    tilt = math.atan2(sin_tilt, zx * nx + zy * ny + zz * nz)
    gain = (tilt / sin_tilt if sin_tilt > 1e-12 else 1.0) / settle
    # the target rates in body axes: R^T (gain e), its x and y rows
    wx = ((1.0 - 2.0 * (qy * qy + qz * qz)) * ex + 2.0 * (qx * qy + qw * qz) * ey
          + 2.0 * (qx * qz - qw * qy) * ez) * gain
    wy = (2.0 * (qx * qy - qw * qz) * ex + (1.0 - 2.0 * (qx * qx + qz * qz)) * ey
          + 2.0 * (qy * qz + qw * qx) * ez) * gain
    support = mass * j * gear  # N s m, the most angular impulse the feet give per axis
    p += max(-support, min(support, ixx * (wx - p))) / ixx
    q += max(-support, min(support, iyy * (wy - q))) / iyy
    return (px, py, 0.0, vx * scale, vy * scale, vz, qw, qx, qy, qz, p, q, r)
