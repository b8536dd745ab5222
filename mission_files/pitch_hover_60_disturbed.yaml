name: pitch_hover_60_disturbed
description: >
  Take off to 2 m, pitch nose-up to 60 deg over a smooth 8 s transition and hover there for
  20 s (thesis 4.3.1 / 4.4.3 pitched hover), level out, land and disarm. Realistic SITL:
  actuator lag, rate and range limits, gyroscopic and duct reaction moments, body drag, sensor
  noise. Disturbance: the thesis's d = 5 sin t scaled to this vehicle's actuators, 0.2 N m
  of torque per body axis and 5 N of force per NED axis, sin t. The thesis's 5 N m torque is
  about five times the pitch authority of the lateral tilts (about 1.1 N m), so it cannot be
  rejected by any law; 5 N per axis is its force part unchanged.
airframe: default
seed: 1
initial:
  position_m: [0.0, 0.0, 0.0]     # on the ground
  attitude_deg: [0.0, 0.0, 0.0]
controller:
  law: adaptive
  rate_hz: 250
  L1: [4, 3, 4, 4, 4, 4]          # 1/s; roll, pitch, yaw, north, east, down
  L2: [4, 3, 4, 4, 4, 4]          # pitch moderate: weak, non-minimum-phase channel
  adaptive:
    form: channel
    gamma: 5.0
    delta0: 10.0
    delta_decay_per_s: 0.1
    delta_floor: 0.02
    rho_max: [3, 3, 3, 2, 2, 2]
    freeze_on_saturation: true
    reset_delta_on_segment: true
segments:
  - takeoff: {altitude_m: 2.0, duration_s: 6.0}
  - hold: {position_m: [0.0, 0.0, -2.0], attitude_deg: [0.0, 60.0, 0.0], transition_s: 8.0, duration_s: 20.0}
  - land: {duration_s: 6.0, level_s: 8.0}
acceptance:                       # over the pitched hold, after its transition
  scored: [hold]
  rms_position_m: 0.05
  rms_attitude_deg: 2.0
sim:
  effects: {actuator_dynamics: true, gyroscopic: true, reaction: true, drag: true, wind: true, disturbance: true, ground: true}
  sensors:
    attitude_noise_deg: 0.05
    rate_noise_deg_s: 0.3
    position_noise_m: 0.003
    velocity_noise_m_s: 0.01
  disturbance:
    torque_n_m: [0.2, 0.2, 0.2]   # body FRD
    force_n: [5.0, 5.0, 5.0]      # NED
    frequency_rad_s: 1.0
