"""The independent plant of the dual-duct vehicle: :class:`Plant`, the stateful wrapper.

This is not the thesis control model (:mod:`autopilot.control.model` is never imported): it is
derived from the actual actuator states so that the controller is tested against physics it
did not write. README "Missions in the realistic SITL" lists the effects a mission turns on.

Frames and units
    Position and velocity NED [m, m/s]; attitude a unit quaternion (w, x, y, z) rotating body
    FRD to NED; body rates FRD [rad/s]; loads in body FRD [N, N m] except the disturbance
    force and the wind (NED). The thesis body axes (x fwd, y left, z up) are FRD rotated
    180 deg about x. Duct 1 is the right duct, 2 the left.

State
    The rigid body is the 13-tuple (x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r); the six
    actuators T1, T2 [N], alpha1, alpha2, beta1, beta2 [rad] carry their rates and set-points;
    the fan speeds are w_i = sqrt(T_i / k_t). :attr:`Plant.state` copies all of it into a
    :class:`~sitl.plant_state.PlantState`.

Loads, all in body FRD:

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
  Coulomb friction on sliding and yaw, with lever arm l; the landing gear, a square of
  half-width ``gear_half_width``, levels roll and pitch with at most N x half-width, so a
  large enough moment tips the vehicle or lifts a side: :func:`~sitl.dynamics.ground_contact`).

The ground is flat, except under a start on the ground: a start pose tilted in roll or pitch
stands on a pad sloped to that attitude (the gear holds it there, as on a ramp; a flat pad
would drop it level at once). The slope ends at the first lift-off: touchdowns are on flat
ground. This keeps a tilted start tilted for the flight controller's pre-arm level check.

Integration: fixed-step RK4 of the rigid body with the actuator-driven loads, wind and d(t)
held over the step (zero-order hold at the step midpoint), quaternion renormalised each step.

Modules
    :mod:`sitl.plant_state` the truth-state record; :mod:`sitl.actuator_dynamics` actuator lag,
    slew and range, fan speeds; :mod:`sitl.dynamics` the pure right-hand side, RK4 step and
    ground contact; :mod:`sitl.wrench` the loads by effect, formulated apart to cross-check;
    :mod:`sitl.environment` wind and d(t); :mod:`sitl.sensors` what is published.

How to add an effect
    Add its switch to :class:`~sitl.scenario.Effects`; add its load to
    :func:`~sitl.dynamics.actuator_loads` (if it follows from the actuators) or to
    :func:`~sitl.dynamics.rigid_body_derivative` (if it depends on the body state), in plain
    float math; add it as its own key to :func:`~sitl.wrench.wrench_by_effect` in vector form;
    and add a test in ``tests/sitl/test_plant_consistency.py`` that the two agree.
"""

from __future__ import annotations

import numpy as np

from autopilot.frames import euler_to_quaternion, quaternion_to_euler
from autopilot.types import ActuatorCommand, Vec3, VehicleState
from autopilot.vehicle.airframe import Airframe
from sitl.actuator_dynamics import Actuators
from sitl.dynamics import (
    actuator_loads,
    external_loads,
    ground_contact,
    held_inputs,
    rigid_body_derivative,
)
from sitl.environment import Disturbance, Wind
from sitl.jit import integrator
from sitl.plant_state import PlantState
from sitl.scenario import InitialState, SimConfig
from sitl.sensors import Sensors
from sitl.wrench import Wrench, wrench_by_effect

LEVELLING_S = 0.1  # s, time constant of the gear's levelling (sitl.dynamics.ground_contact):
# about the time the default airframe takes to fall a few degrees onto its gear about one foot,
# sqrt(2 theta (I + m w^2) / (m g w)) = 0.14 s at theta = 7.5 deg. Touchdowns of draws past the
# pitch authority depend on it: at 0.05 s the controller's rate damping, fighting the levelling,
# bounced 4 of the first 30 draws of campaigns/pitch_hover_30_laws.yaml (adaptive) off the ground
FLAT = (0.0, 0.0, 1.0)  # body z axis NED at rest on flat ground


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
        self.airframe = af = airframe
        self.config = config = config if config is not None else SimConfig()
        self.seed = config.seed if seed is None else seed
        self.dt = config.dt
        self.effects = fx = config.effects
        wind_seq, sensor_seq = np.random.SeedSequence(self.seed).spawn(2)
        self.wind = Wind(config.wind, self.dt, np.random.default_rng(wind_seq),
                         enabled=fx.wind)
        self.disturbance = Disturbance(config.disturbance, enabled=fx.disturbance)
        self.sensors = Sensors(config.sensors, np.random.default_rng(sensor_seq))
        self.actuators = Actuators(af, self.dt, dynamics=fx.actuator_dynamics)
        self._rk4 = integrator()  # dynamics.rk4_step, or numba's compilation of it (sitl.jit)
        # pivots L_1 = [s, -l, h], L_2 = [s, l, h] (3.45) in thesis axes -> FRD
        self._geo = (af.s, af.l, -af.h, af.s, -af.l, -af.h, af.c, af.rotor_inertia,
                     af.duct_inertia)
        drag = config.drag
        self._drag = fx.drag and any(v > 0.0 for v in (*drag.linear_n_s_m,
                                                       *drag.quadratic_n_s2_m2))
        self._inv_m = 1.0 / af.mass
        self._body = (*drag.linear_n_s_m, *drag.quadratic_n_s2_m2, self._drag, self._inv_m,
                      af.ixx, af.iyy, af.izz)
        self._still = external_loads((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), self._inv_m, af.gravity)
        self._contact = (config.ground.friction, af.mass, af.l, af.ixx, af.iyy, af.izz,
                         af.gear_half_width, max(LEVELLING_S, 2.0 * self.dt))
        self._rest = FLAT  # body z axis NED the gear holds on the ground under the vehicle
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
        x = [*map(float, ini.position_m), *map(float, ini.velocity_m_s), *quat,
             *map(float, ini.rates_rad_s)]
        self._t0 = 0.0
        self._steps = 0
        self.actuators.reset()
        self.on_ground = self.effects.ground and x[2] >= 0.0
        if self.on_ground:
            x[2] = 0.0
        self._x: tuple[float, ...] = tuple(x)
        self._rest = self._start_pad()
        self.sensors.reset()

    def set_state(self, state: PlantState) -> None:
        """Set the full truth state, actuators included (not clipped: for tests and set-up).

        The command is set to the actuator state so that it is held; fan speeds follow from
        the thrusts.
        """
        q = np.asarray(state.quaternion, dtype=float)
        q = q / np.linalg.norm(q)
        self._x = (*map(float, state.position), *map(float, state.velocity), *map(float, q),
                   *map(float, state.rates))
        self._t0 = float(state.t)
        self._steps = 0
        self.actuators.hold((*state.thrust, *state.alpha, *state.beta),
                            (*state.thrust_rate, *state.alpha_rate, *state.beta_rate))
        self.on_ground = bool(self.effects.ground and self._x[2] >= 0.0)
        self._rest = self._start_pad()
        self.sensors.reset()

    def _start_pad(self) -> tuple[float, float, float]:
        """The ground's rest direction of the body z axis under a start: the start's own body
        z axis on the ground (a pad sloped to its roll and pitch), flat in the air."""
        if not self.on_ground:
            return FLAT
        _, _, _, _, _, _, qw, qx, qy, qz = self._x[:10]
        return (2.0 * (qx * qz + qw * qy), 2.0 * (qy * qz - qw * qx),
                1.0 - 2.0 * (qx * qx + qy * qy))

    @property
    def t(self) -> float:
        """Simulation time [s]."""
        return self._t0 + self._steps * self.dt

    @property
    def state(self) -> PlantState:
        """A copy of the truth state."""
        x, act = self._x, self.actuators
        a, r = act.state, act.rate
        return PlantState(
            t=self.t,
            position=np.array(x[0:3]),
            velocity=np.array(x[3:6]),
            quaternion=np.array(x[6:10]),
            rates=np.array(x[10:13]),
            thrust=np.array(a[0:2]),
            alpha=np.array(a[2:4]),
            beta=np.array(a[4:6]),
            fan_speed=np.array(act.fan),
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
        self.actuators.set_command(cmd)

    @property
    def command(self) -> ActuatorCommand:
        """The clipped set-points being tracked."""
        return self.actuators.command

    # --- integration -----------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps of ``config.dt``."""
        for _ in range(n):
            self._step()

    def _step(self) -> None:
        fx = self.effects
        dt = self.dt
        t_mid = self._t0 + self._steps * dt + 0.5 * dt  # self.t + dt / 2, inlined: hot loop
        mid, rate, acc, fan, dfan = self.actuators.step()
        loads = actuator_loads(self._geo, mid, rate, acc, fan, dfan, fx.gyroscopic, fx.reaction)
        wind = self.wind.step(t_mid) if self._drag else (0.0, 0.0, 0.0)
        if self.disturbance.active:
            ext = external_loads(*self.disturbance.wrench(t_mid), self._inv_m,
                                 self.airframe.gravity)
        else:
            ext = self._still
        x = self._rk4(self._x, held_inputs(loads, ext, wind, self._body), dt)
        self.on_ground = fx.ground and x[2] >= 0.0
        if self.on_ground:
            self._x = ground_contact(x, *self._contact, self._rest)
        else:
            self._x = x
            self._rest = FLAT  # the start's pad is left behind: every touchdown is on flat ground
        self._steps += 1

    # --- evaluation at an arbitrary state (tests, analysis) --------------------------------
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
        act, rate, acc, fan, dfan = self.actuators.inputs_at(s, alpha_accel, beta_accel,
                                                             fan_accel)
        loads = actuator_loads(self._geo, act, rate, acc, fan, dfan, fx.gyroscopic, fx.reaction)
        d = disturbance if disturbance is not None else self.disturbance.wrench(s.t)
        ext = external_loads(*d, self._inv_m, self.airframe.gravity)
        wind = wind_ned if wind_ned is not None else self.wind.value
        k = held_inputs(loads, ext, (float(wind[0]), float(wind[1]), float(wind[2])),
                        self._body)
        qv = np.asarray(s.quaternion, dtype=float)
        dx = rigid_body_derivative(k, *map(float, s.velocity), *map(float, qv),
                                   *map(float, s.rates))
        return np.array(dx[0:3]), np.array(dx[7:10])

    def wrench(self, state: PlantState | None = None, *,
               disturbance: tuple[Vec3, Vec3] | None = None,
               wind_ned: Vec3 | None = None,
               alpha_accel: tuple[float, float] = (0.0, 0.0),
               beta_accel: tuple[float, float] = (0.0, 0.0),
               fan_accel: tuple[float, float] | None = None) -> Wrench:
        """Loads by effect in body FRD, computed apart from the integrator's hot path.

        Same parameters as :meth:`accelerations`; see :func:`sitl.wrench.wrench_by_effect`.
        """
        s = state if state is not None else self.state
        inputs = self.actuators.inputs_at(s, alpha_accel, beta_accel, fan_accel)
        return wrench_by_effect(
            self.airframe, self.effects, self.config.drag if self._drag else None, s, inputs,
            wind_ned if wind_ned is not None else self.wind.value,
            disturbance if disturbance is not None else self.disturbance.wrench(s.t))
