# The shipped adaptive block against the one before its per-channel gain cap, pitch bias gain and
# roll/yaw nu low-pass (docs/control.md, "Gains"), and the tuned PID, on held-apart draws
# (the tuning campaign's parameters; no tuning draw, no held-out draw).
# Run: dualduct campaign campaigns/pitch_hover_30_gain_check_caps.yaml
name: pitch_hover_30_gain_check_caps
description: per-channel u2 gain cap, pitch bias gain and roll/yaw low-pass, on held-apart draws
mission: ../mission_files/pitch_hover_30.yaml
runs: 20
seed: 11
laws:
  shipped: {}                       # the mission's controller block as it is
  previous: {accel_filter_hz: [20, 3, 20, 4, 4, 4], adaptive: {delta0: 1.0, delta_decay_per_s: 0.5, delta_floor: 0.0, form: channel, freeze_on_saturation: true, gamma: 20.0, leakage: sigma, leakage_factor: 2.0, max_gain_per_s: 60, q_filter_rad_s: 1.0, reset_delta_on_segment: false, rho_max: [3, 3, 3, 2, 2, 2]}, bias: {bound: [1, 10, 1, 3, 3, 3], gain_per_s2: 4}}
  pid: {law: pid, pid: {att_p: [5.0998, 2.5499, 3.8249], pos_p: [2.7036, 2.7036, 4.0558], rate_i: [5.5764, 2.7882, 2.7882], rate_p: [4.0577, 2.0288, 3.0433], vel_i: [0.581, 0.581, 0.8716], vel_p: [1.1462, 1.1462, 1.5284]}}
parameters:
  mass_scale: {uniform: [0.85, 1.15]}
  inertia_scale: {uniform: [0.9, 1.1]}
  com_s_m: {uniform: [-0.03, 0.03]}           # m, centre of mass fore/aft of the pivots
  com_h_m: {uniform: [-0.03, 0.03]}           # m, and above/below them
  k_t_scale: {uniform: [0.9, 1.1]}
  c_scale: {uniform: [0.9, 1.1]}
  thrust_time_constant_scale: {uniform: [0.8, 1.2]}
  tilt_time_constant_scale: {uniform: [0.8, 1.2]}
  gust_m_s: {uniform: [0.0, 4.0]}             # m/s peak, 2 s 1-cosine at t = 16 s (in the hold)
  gust_direction_deg: {uniform: [0.0, 360.0]}
  gust_start_s: {value: 16.0}
  sensor_latency_s: {uniform: [0.0, 0.010]}
  initial_yaw_deg: {uniform: [-10.0, 10.0]}
