name: waypoint_tour
description: >
  Take off to 2 m and fly a 6-DOF waypoint tour: each waypoint is reached over a smooth 6 s
  minimum-jerk transition and held for 4 s. It changes position and yaw together, holds a
  pitched (15 deg nose-up) pose while climbing, a rolled (10 deg) pose while sidestepping,
  and turns through 180 deg of yaw, all while the position is held independently of the
  attitude (fully actuated). Then level out, land and disarm. Realistic SITL: actuator lag,
  rate and range limits, gyroscopic and duct reaction moments, body drag, sensor noise.
airframe: default
seed: 1
initial:
  position_m: [0.0, 0.0, 0.0]     # on the ground
  attitude_deg: [0.0, 0.0, 0.0]
controller:
  law: adaptive
  rate_hz: 250
  # 1/s; roll, pitch, yaw, north, east, down. Moderate nominal gains: the measured position
  # noise goes through L1 L2 into the duct tilts, whose reaction moments land on the weak
  # pitch axis (pitch/north above ~8 go unstable); pitch stays low (non-minimum-phase).
  # Tuned with the steady-disturbance estimate and the prediction (campaigns/tuned/
  # pitch_hover_30_adaptive.yaml says how): more damping (L1 + L2) and less stiffness
  # (L1 L2) on the rotation than equal L1 and L2 give.
  L1: [18.3, 6.1, 18.3, 3.9, 3.9, 3.9]
  L2: [8.3, 2.76, 8.3, 4.7, 4.7, 4.7]
  adaptive:
    form: channel
    gamma: 20.0                   # rho_hat follows the disturbance within 1/(gamma sigma) ~ 4 s
    delta0: 1.0                   # delta(t) = delta0 e^(-0.5 t): at the cap before the takeoff ends
    delta_decay_per_s: 0.5
    delta_floor: 0.0              # the gain cap bounds u2's gain; a floor would break rho ~ bound
    rho_max: [3, 3, 3, 2, 2, 2]   # above the disturbance per channel (rad/s^2, m/s^2)
    max_gain_per_s: [15, 30, 15, 60, 60, 60]  # boundary layer delta_j >= rho_j^2 / G_j; roll, yaw 15:
                                  # at 60 that small-signal gain and the link latency rang them at 3-8 Hz
                                  # (the bias estimate below takes the steady part); pitch 30 keeps
                                  # 20 ms of latency margin; translation 60 against time-varying forces
    q_filter_rad_s: 1.0           # u2 and adaptation on low-passed Q: full gain at the
                                  # disturbance (1 rad/s), integrator-like roll-off above
    freeze_on_saturation: true
    reset_delta_on_segment: false  # not needed with the gain cap; a reset weakens u2 at each segment
    leakage: sigma                # sigma-modification (Ioannou and Kokotovic 1983): rho_hat falls
    leakage_factor: 2.0           # again; settles at 2 x a constant bound |M^-1 d|_j (about 1.3 x a
                                  # sinusoid's), sigma_j from L2_j and the gain cap
  # Hz, low-pass of nu per channel: pitch 3 Hz, not the default 10 (the lateral tilts carry
  # pitch; at 10 and 5 Hz a pitched hover with 8 ms latency and doubled sensor noise moved them
  # at 0.48 and 0.28 of their slew rate RMS, past the quarter the acceptance allows; 3 Hz: 0.21)
  accel_filter_hz: [80, 3, 20, 4, 4, 4]  # roll 80 Hz: less phase lag in its loop than 20; yaw 20:
                                  # at 80 the tour's heading changes moved the tilts at 0.23 of their
                                  # slew rate RMS (p99 0.89), at 20 Hz 0.14 (0.41)
  bias:                           # the steady part of M^-1 d per channel (autopilot/control/bias.py)
    gain_per_s2: [4, 12, 4, 4, 4, 4]  # Gamma_j [1/s^2]: D_hat settles in (L2_j + k_j) / Gamma_j, k_j <= G_j
                                  # u2's gain; pitch 12: 2.7 s (at 4 a CoM offset left 0.1 deg)
    bound: [1, 10, 1, 3, 3, 3]    # rad/s^2, m/s^2: a CoM 3 cm off the pivots is ~9 rad/s^2 of pitch,
                                  # a 15 % mass error 1.5 m/s^2
  predict: true                   # each state moved forward by its measured age + half a period
  predict_channels: [1, 0, 1, 1, 1, 1]  # not pitch: the model lacks the gyroscopic reaction that
                                  # makes pitch non-minimum-phase, its predicted pitch is wrong
segments:
  - takeoff: {altitude_m: 2.0, duration_s: 6.0}
  - waypoints:
      transition_s: 6.0
      dwell_s: 4.0
      points:
        - {position_m: [1.0, 0.0, -2.0], attitude_deg: [0.0, 0.0, 45.0]}
        - {position_m: [1.0, 1.0, -2.5], attitude_deg: [0.0, 15.0, 90.0]}
        - {position_m: [0.0, 1.0, -2.5], attitude_deg: [10.0, 0.0, 180.0]}
        - {position_m: [0.0, 0.0, -2.0], attitude_deg: [0.0, 0.0, 90.0]}
        - {position_m: [0.0, 0.0, -2.0], attitude_deg: [0.0, 0.0, 0.0]}
  - land: {duration_s: 6.0}
acceptance:                       # over each waypoint's dwell (after its transition)
  scored: [waypoints]
  rms_position_m: 0.02            # the project goal: 2 cm, 1 deg RMS
  rms_attitude_deg: 1.0           # the project goal: 2 cm, 1 deg RMS
sim:
  effects: {actuator_dynamics: true, gyroscopic: true, reaction: true, drag: true, wind: true, disturbance: true, ground: true}
  sensors:
    attitude_noise_deg: 0.05
    rate_noise_deg_s: 0.3
    position_noise_m: 0.003
    velocity_noise_m_s: 0.01
