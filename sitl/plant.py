"""Independent Newton-Euler plant of the dual-duct vehicle in NED / body FRD (SPEC section 4).

This is not the thesis control model (:mod:`autopilot.control.model` is never imported): it is
derived from the actual actuator states so that the controller is tested against physics it
did not write.

State: position and velocity (NED), attitude quaternion (w, x, y, z) rotating body FRD to NED,
body rates (FRD), actuator states T_i, alpha_i, beta_i with their rates, fan speeds
w_i = sqrt(T_i / k_t). Duct 1 is the right duct, 2 the left.

Loads, all in body FRD (the thesis body axes x fwd, y left, z up rotated 180 deg about x):

* thrust F_i = T_i a_i, a_i = [sin a cos b, sin b, cos a cos b] in thesis axes (3.32),
  applied at the pivot L_1 = [s, -l, h], L_2 = [s, l, h] (3.44), (3.45);
* fan drag torques -c F_1 and +c F_2: right fan counter-clockwise, left clockwise (3.46);
* gyroscopic moments (3.35)-(3.42): rotor momentum h_i = I_r w_i sigma_i a_i (sigma_1 = +1,
  sigma_2 = -1), moment -(dh_i/dt)_body - omega x h_i, dh_i/dt from spin-up and tilt rates;
* duct reaction moments (3.43): ducts of inertia I_d about their tilt axes, tilt angular
  velocity omega_d = alpha' y - beta' R_y(alpha) x (thesis axes), moment
  -I_d (omega_d' + omega x omega_d);
* body drag -(k_lin v + k_quad |v| v) per body axis on the air-relative velocity;
* the generalized disturbance d(t) of (3.49): body torque and NED force;
* gravity, and ground contact at z = 0 NED: a constraint applied after each step (inelastic,
  Coulomb friction on sliding and, with lever arm l, on rotation; no tipping over).

Integration: fixed-step RK4 of the rigid body with the actuator-driven loads, wind and d(t)
held over the step (zero-order hold at the step midpoint), quaternion renormalised each step.
The hot path is plain float math: small numpy arrays cost about 1 us per operation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from autopilot.frames import euler_to_quaternion, quaternion_to_euler, thrust_vector_frd
from autopilot.types import ActuatorCommand, Vec3, VehicleState
from autopilot.vehicle.airframe import Airframe
from sitl.environment import Disturbance, Wind
from sitl.scenario import InitialState, SimConfig
from sitl.sensors import Sensors

SPIN = (1.0, -1.0)  # spin direction of each rotor along its thrust axis (3.46)


def _zeros3() -> np.ndarray:
    return np.zeros(3)


def _zeros2() -> np.ndarray:
    return np.zeros(2)


@dataclass
class PlantState:
    """Truth state of the plant (NED / FRD, SI units)."""

    t: float = 0.0  # s
    position: np.ndarray = field(default_factory=_zeros3)  # m, NED
    velocity: np.ndarray = field(default_factory=_zeros3)  # m/s, NED
    quaternion: np.ndarray = field(
        default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))  # (w, x, y, z), FRD -> NED
    rates: np.ndarray = field(default_factory=_zeros3)  # rad/s, body FRD (p, q, r)
    thrust: np.ndarray = field(default_factory=_zeros2)  # N, per duct
    alpha: np.ndarray = field(default_factory=_zeros2)  # rad, longitudinal tilts
    beta: np.ndarray = field(default_factory=_zeros2)  # rad, lateral tilts
    fan_speed: np.ndarray = field(default_factory=_zeros2)  # rad/s, sqrt(T / k_t)
    on_ground: bool = False  # resting on (or touching) the ground
    thrust_rate: np.ndarray = field(default_factory=_zeros2)  # N/s, over the last step
    alpha_rate: np.ndarray = field(default_factory=_zeros2)  # rad/s
    beta_rate: np.ndarray = field(default_factory=_zeros2)  # rad/s

    @property
    def attitude(self) -> Vec3:
        """ZYX Euler angles (roll, pitch, yaw) [rad] of the quaternion."""
        q = self.quaternion
        return quaternion_to_euler((float(q[0]), float(q[1]), float(q[2]), float(q[3])))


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


def rotation_matrix(q: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """Rotation matrix FRD -> NED of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _loads(geo: tuple[float, ...], act: list[float], rate: list[float], acc: tuple[float, ...],
           fan: tuple[float, float], dfan: tuple[float, float], gyroscopic: bool,
           reaction: bool) -> tuple[float, ...]:
    """Body force, body torque and stored angular momentum from the actuator states.

    Parameters
    ----------
    geo : tuple
        (L1x, L1y, L1z, L2x, L2y, L2z, c, I_r, I_d), pivots in FRD [m].
    act : list
        [T1, T2, alpha1, alpha2, beta1, beta2] [N, rad].
    rate : list
        Their time derivatives [N/s, rad/s].
    acc : tuple
        (alpha1'', alpha2'', beta1'', beta2'') [rad/s^2].
    fan, dfan : tuple
        Fan speeds [rad/s] and their derivatives [rad/s^2].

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


def _derivative(k: tuple[float, ...], vx: float, vy: float, vz: float, qw: float, qx: float,
                qy: float, qz: float, p: float, q: float, r: float) -> tuple[float, ...]:
    """Rigid-body derivative: NED acceleration, quaternion rate, body angular acceleration.

    ``k`` holds the loads held over the step: (Fx, Fy, Fz, Mx, My, Mz, hx, hy, hz) body FRD,
    the NED specific force of gravity and disturbance (3), the wind NED (3), drag
    coefficients (6), a drag flag, 1/m, Ixx, Iyy, Izz.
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


class Plant:
    """The dual-duct vehicle: rigid body, actuators, environment and sensors.

    Parameters
    ----------
    airframe : Airframe
        Mass, inertia, geometry, fan and actuator parameters.
    config : SimConfig, optional
        Scenario settings; :class:`SimConfig` defaults when omitted.
    seed : int, optional
        Seed of every random generator (turbulence, sensors); ``config.seed`` when omitted.
    """

    def __init__(self, airframe: Airframe, config: SimConfig | None = None,
                 seed: int | None = None) -> None:
        self.airframe = airframe
        self.config = config = config if config is not None else SimConfig()
        self.seed = config.seed if seed is None else seed
        self.dt = config.dt
        fx = config.effects
        self.effects = fx
        af = airframe
        wind_seq, sensor_seq = np.random.SeedSequence(self.seed).spawn(2)
        self.wind = Wind(config.wind, self.dt, np.random.default_rng(wind_seq),
                         enabled=fx.wind)
        self.disturbance = Disturbance(config.disturbance, enabled=fx.disturbance)
        self.sensors = Sensors(config.sensors, np.random.default_rng(sensor_seq))
        # pivots L_1 = [s, -l, h], L_2 = [s, l, h] (3.45) in thesis axes -> FRD
        self._geo = (af.s, af.l, -af.h, af.s, -af.l, -af.h, af.c, af.rotor_inertia,
                     af.duct_inertia)
        lims = (af.thrust, af.thrust, af.alpha, af.alpha, af.beta, af.beta)
        self._lo = [lim.minimum for lim in lims]
        self._hi = [lim.maximum for lim in lims]
        self._max_step = [lim.rate * self.dt for lim in lims]
        self._decay = [math.exp(-self.dt / lim.time_constant) if lim.time_constant > 0 else 0.0
                       for lim in lims]
        drag = config.drag
        self._drag = fx.drag and any(v > 0.0 for v in (*drag.linear_n_s_m,
                                                       *drag.quadratic_n_s2_m2))
        self._drag_k = (*drag.linear_n_s_m, *drag.quadratic_n_s2_m2)
        self._friction = config.ground.friction
        self.reset()

    # --- state ---------------------------------------------------------------------------
    def reset(self, initial: InitialState | None = None) -> None:
        """Put the vehicle in an initial state with fans stopped and ducts centred.

        Parameters
        ----------
        initial : InitialState, optional
            ``config.initial`` when omitted (on the ground at the origin by default).
        """
        ini = initial if initial is not None else self.config.initial
        quat = euler_to_quaternion(*ini.attitude_rad)
        self._x = [*map(float, ini.position_m), *map(float, ini.velocity_m_s), *quat,
                   *map(float, ini.rates_rad_s)]
        self._t0 = 0.0
        self._steps = 0
        self._act = [0.0] * 6
        self._rate = [0.0] * 6
        self._cmd = [0.0] * 6
        self._fan = [0.0, 0.0]
        self.on_ground = self.effects.ground and self._x[2] >= 0.0
        if self.on_ground:
            self._x[2] = 0.0
        self.sensors.reset()

    def set_state(self, state: PlantState) -> None:
        """Set the full truth state, actuators included (not clipped: for tests and set-up).

        The command is set to the actuator state so that it is held; fan speeds follow from
        the thrusts.
        """
        q = np.asarray(state.quaternion, dtype=float)
        q = q / np.linalg.norm(q)
        self._x = [*map(float, state.position), *map(float, state.velocity), *map(float, q),
                   *map(float, state.rates)]
        self._t0 = float(state.t)
        self._steps = 0
        self._act = [float(v) for v in (*state.thrust, *state.alpha, *state.beta)]
        self._rate = [float(v) for v in (*state.thrust_rate, *state.alpha_rate,
                                         *state.beta_rate)]
        self._cmd = list(self._act)
        self._fan = [self._fan_speed(self._act[0]), self._fan_speed(self._act[1])]
        self.on_ground = bool(self.effects.ground and self._x[2] >= 0.0)
        self.sensors.reset()

    @property
    def t(self) -> float:
        """Simulation time [s]."""
        return self._t0 + self._steps * self.dt

    @property
    def state(self) -> PlantState:
        """A copy of the truth state."""
        x, a, r = self._x, self._act, self._rate
        return PlantState(
            t=self.t,
            position=np.array(x[0:3]),
            velocity=np.array(x[3:6]),
            quaternion=np.array(x[6:10]),
            rates=np.array(x[10:13]),
            thrust=np.array(a[0:2]),
            alpha=np.array(a[2:4]),
            beta=np.array(a[4:6]),
            fan_speed=np.array(self._fan),
            on_ground=self.on_ground,
            thrust_rate=np.array(r[0:2]),
            alpha_rate=np.array(r[2:4]),
            beta_rate=np.array(r[4:6]),
        )

    def vehicle_state(self) -> VehicleState:
        """Truth as a NED :class:`VehicleState` (Euler angles from the quaternion)."""
        x = self._x
        return VehicleState(t=self.t, position=(x[0], x[1], x[2]), velocity=(x[3], x[4], x[5]),
                            attitude=quaternion_to_euler((x[6], x[7], x[8], x[9])),
                            rates=(x[10], x[11], x[12]))

    def measure(self) -> VehicleState:
        """What the sensors publish now: noisy, biased and delayed truth."""
        return self.sensors.measure(self.vehicle_state())

    # --- actuators -------------------------------------------------------------------------
    def set_command(self, cmd: ActuatorCommand) -> None:
        """Set the actuator set-points (physical units), clipped to the airframe ranges.

        Raises
        ------
        ValueError
            A set-point is NaN or infinite.
        """
        raw = (*cmd.thrust, *cmd.alpha, *cmd.beta)
        if not all(math.isfinite(v) for v in raw):
            raise ValueError(f"actuator command must be finite, got {cmd}")
        self._cmd = [min(hi, max(lo, float(v))) for v, lo, hi in zip(raw, self._lo, self._hi,
                                                                      strict=True)]

    @property
    def command(self) -> ActuatorCommand:
        """The clipped set-points being tracked."""
        c = self._cmd
        return ActuatorCommand(thrust=(c[0], c[1]), alpha=(c[2], c[3]), beta=(c[4], c[5]))

    def _fan_speed(self, thrust: float) -> float:
        return math.sqrt(max(thrust, 0.0) / self.airframe.k_t)

    # --- integration -----------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps of ``config.dt``."""
        for _ in range(n):
            self._step()

    def _step(self) -> None:
        dt = self.dt
        fx = self.effects
        t_mid = self.t + 0.5 * dt
        # actuators: exact first-order lag, then slew-rate and range limits, held over the step
        old = self._act
        cmd = self._cmd
        if fx.actuator_dynamics:
            new = []
            lo, hi, dmax, decay = self._lo, self._hi, self._max_step, self._decay
            for j in range(6):
                x = old[j]
                d = cmd[j] + (x - cmd[j]) * decay[j] - x
                if d > dmax[j]:
                    d = dmax[j]
                elif d < -dmax[j]:
                    d = -dmax[j]
                x += d
                new.append(hi[j] if x > hi[j] else lo[j] if x < lo[j] else x)
        else:
            new = list(cmd)
        inv_dt = 1.0 / dt
        rate = [(new[j] - old[j]) * inv_dt for j in range(6)]
        prev = self._rate
        acc = ((rate[2] - prev[2]) * inv_dt, (rate[3] - prev[3]) * inv_dt,
               (rate[4] - prev[4]) * inv_dt, (rate[5] - prev[5]) * inv_dt)
        w_old = self._fan
        w_new = [self._fan_speed(new[0]), self._fan_speed(new[1])]
        if fx.actuator_dynamics:
            # actuators ramp over the step: hold their midpoint values
            mid = [0.5 * (old[j] + new[j]) for j in range(6)]
            fan = (0.5 * (w_old[0] + w_new[0]), 0.5 * (w_old[1] + w_new[1]))
        else:
            mid, fan = new, (w_new[0], w_new[1])
        dfan = ((w_new[0] - w_old[0]) * inv_dt, (w_new[1] - w_old[1]) * inv_dt)
        self._act, self._rate, self._fan = new, rate, w_new

        loads = _loads(self._geo, mid, rate, acc, fan, dfan, fx.gyroscopic, fx.reaction)
        wind = self.wind.step(t_mid) if self._drag else (0.0, 0.0, 0.0)
        self._integrate(loads, self._external(t_mid), wind)
        self._steps += 1

    def _external(self, t: float) -> tuple[float, float, float, float, float, float]:
        """Disturbance torque (body FRD) and NED specific force of gravity and disturbance."""
        g = self.airframe.gravity
        if not self.disturbance.active:
            return (0.0, 0.0, 0.0, 0.0, 0.0, g)
        (tx, ty, tz), (fx, fy, fz) = self.disturbance.wrench(t)
        inv_m = 1.0 / self.airframe.mass
        return (tx, ty, tz, fx * inv_m, fy * inv_m, fz * inv_m + g)

    def _constants(self, loads: tuple[float, ...], ext: tuple[float, ...],
                   wind: tuple[float, float, float]) -> tuple[float, ...]:
        af = self.airframe
        fbx, fby, fbz, mx, my, mz, hx, hy, hz = loads
        return (fbx, fby, fbz, mx + ext[0], my + ext[1], mz + ext[2], hx, hy, hz,
                ext[3], ext[4], ext[5], wind[0], wind[1], wind[2], *self._drag_k,
                self._drag, 1.0 / af.mass, af.ixx, af.iyy, af.izz)

    def _integrate(self, loads: tuple[float, ...], ext: tuple[float, ...],
                   wind: tuple[float, float, float]) -> None:
        k = self._constants(loads, ext, wind)
        dt = self.dt
        h = 0.5 * dt
        f = _derivative
        px, py, pz, vx, vy, vz, qw, qx, qy, qz, p, q, r = self._x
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
        qw, qx, qy, qz = qw * n, qx * n, qy * n, qz * n
        if self.effects.ground and pz >= 0.0:
            # inelastic contact: the ground removes the downward velocity; the normal impulse
            # per unit mass j bounds Coulomb friction on sliding and (lever arm l) on rotation
            j = vz if vz > 0.0 else 0.0
            pz = 0.0
            vz = min(vz, 0.0)
            dv = self._friction * j
            speed = math.hypot(vx, vy)
            scale = max(0.0, 1.0 - dv / speed) if speed > 0.0 else 0.0
            vx, vy = vx * scale, vy * scale
            af = self.airframe
            dw = dv * af.mass * af.l
            p = math.copysign(max(0.0, abs(p) - dw / af.ixx), p)
            q = math.copysign(max(0.0, abs(q) - dw / af.iyy), q)
            r = math.copysign(max(0.0, abs(r) - dw / af.izz), r)
            self.on_ground = True
        else:
            self.on_ground = False
        self._x = [px, py, pz, vx, vy, vz, qw, qx, qy, qz, p, q, r]

    # --- evaluation at an arbitrary state (tests, analysis) --------------------------------
    def _actuator_inputs(self, s: PlantState, alpha_accel: tuple[float, float],
                         beta_accel: tuple[float, float],
                         fan_accel: tuple[float, float] | None
                         ) -> tuple[list[float], list[float], tuple[float, ...],
                                    tuple[float, float], tuple[float, float]]:
        act = [float(v) for v in (*s.thrust, *s.alpha, *s.beta)]
        rate = [float(v) for v in (*s.thrust_rate, *s.alpha_rate, *s.beta_rate)]
        acc = (float(alpha_accel[0]), float(alpha_accel[1]),
               float(beta_accel[0]), float(beta_accel[1]))
        fan = (self._fan_speed(act[0]), self._fan_speed(act[1]))
        if fan_accel is None:
            # w = sqrt(T / k_t) -> w' = T' / (2 k_t w)
            k_t = self.airframe.k_t
            fan_accel = tuple(rate[i] / (2.0 * k_t * fan[i]) if fan[i] > 0.0 else 0.0
                              for i in range(2))
        return act, rate, acc, fan, (float(fan_accel[0]), float(fan_accel[1]))

    def _disturbance_at(self, t: float, disturbance: tuple[Vec3, Vec3] | None
                        ) -> tuple[Vec3, Vec3]:
        if disturbance is not None:
            return disturbance
        return self.disturbance.wrench(t)

    def accelerations(self, state: PlantState | None = None, *,
                      disturbance: tuple[Vec3, Vec3] | None = None,
                      wind_ned: Vec3 | None = None,
                      alpha_accel: tuple[float, float] = (0.0, 0.0),
                      beta_accel: tuple[float, float] = (0.0, 0.0),
                      fan_accel: tuple[float, float] | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """Evaluate the rigid-body derivative used by the integrator at any state and input.

        Ground contact (a constraint applied after each step) is not included.

        Parameters
        ----------
        state : PlantState, optional
            State with actuator states and rates; the current state when omitted.
        disturbance : (torque, force), optional
            d as (body FRD torque [N m], NED force [N]); d(state.t) of the scenario when
            omitted (zero when the disturbance effect is off).
        wind_ned : Vec3, optional
            Wind [m/s] NED for the drag; the current wind when omitted.
        alpha_accel, beta_accel : (float, float)
            Tilt accelerations [rad/s^2] for the reaction moments.
        fan_accel : (float, float), optional
            Fan accelerations [rad/s^2]; from ``thrust_rate`` when omitted.

        Returns
        -------
        accel_ned : ndarray, shape (3,)
            Acceleration [m/s^2], NED.
        angular_accel_frd : ndarray, shape (3,)
            Body angular acceleration omega' [rad/s^2], FRD.
        """
        s = state if state is not None else self.state
        fx = self.effects
        act, rate, acc, fan, dfan = self._actuator_inputs(s, alpha_accel, beta_accel, fan_accel)
        loads = _loads(self._geo, act, rate, acc, fan, dfan, fx.gyroscopic, fx.reaction)
        (tx, ty, tz), (gx, gy, gz) = self._disturbance_at(s.t, disturbance)
        inv_m = 1.0 / self.airframe.mass
        ext = (tx, ty, tz, gx * inv_m, gy * inv_m, gz * inv_m + self.airframe.gravity)
        wind = tuple(wind_ned) if wind_ned is not None else self.wind.value
        k = self._constants(loads, ext, wind)
        qv = np.asarray(s.quaternion, dtype=float)
        d = _derivative(k, *map(float, s.velocity), *map(float, qv), *map(float, s.rates))
        return np.array(d[0:3]), np.array(d[7:10])

    def wrench(self, state: PlantState | None = None, *,
               disturbance: tuple[Vec3, Vec3] | None = None,
               wind_ned: Vec3 | None = None,
               alpha_accel: tuple[float, float] = (0.0, 0.0),
               beta_accel: tuple[float, float] = (0.0, 0.0),
               fan_accel: tuple[float, float] | None = None) -> Wrench:
        """Loads by effect in body FRD, computed separately from the integrator's hot path.

        Same parameters as :meth:`accelerations`. The rotor momentum rate is formed as
        omega_tilt x h (the axis turns with the duct), independently of the hot path's
        partial derivatives of the thrust axis.
        """
        s = state if state is not None else self.state
        af, fx = self.airframe, self.effects
        act, rate, acc, fan, dfan = self._actuator_inputs(s, alpha_accel, beta_accel, fan_accel)
        omega = np.asarray(s.rates, dtype=float)
        rot = rotation_matrix(s.quaternion)
        flip = np.array([1.0, -1.0, -1.0])
        pivots = (flip * np.array([af.s, -af.l, af.h]), flip * np.array([af.s, af.l, af.h]))
        zero = np.zeros(3)
        force = dict.fromkeys(("thrust", "fan_drag", "gyroscopic", "reaction", "drag",
                               "disturbance", "gravity"), zero)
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
        if fx.gyroscopic:
            m = zero
            for i in range(2):
                axis = np.array(thrust_vector_frd(1.0, act[2 + i], act[4 + i]))
                h = af.rotor_inertia * SPIN[i] * fan[i] * axis
                dh = af.rotor_inertia * SPIN[i] * dfan[i] * axis + np.cross(tilt_rates[i], h)
                m = m - dh - np.cross(omega, h)
            torque["gyroscopic"] = m
        if fx.reaction:
            i_d = af.duct_inertia
            torque["reaction"] = sum(-i_d * (duct_rates[i] + np.cross(omega, tilt_rates[i]))
                                     for i in range(2))
        if self._drag:
            wind = np.asarray(wind_ned if wind_ned is not None else self.wind.value, dtype=float)
            u = rot.T @ (np.asarray(s.velocity, dtype=float) - wind)
            k = self.config.drag
            force["drag"] = -(np.asarray(k.linear_n_s_m) + np.asarray(k.quadratic_n_s2_m2)
                              * np.abs(u)) * u
        d_torque, d_force = self._disturbance_at(s.t, disturbance)
        torque["disturbance"] = np.asarray(d_torque, dtype=float)
        force["disturbance"] = rot.T @ np.asarray(d_force, dtype=float)
        force["gravity"] = rot.T @ np.array([0.0, 0.0, af.mass * af.gravity])
        return Wrench(force=force, torque=torque)
