# The gains dualduct tune found, checked on draws the tuning never saw (the latency drawn in 7.5-10 ms):
# the starting gains, the tuner's point and the halfway point the missions fly
# (docs/control.md, "Gains"). Run: dualduct campaign campaigns/pitch_hover_30_gain_check_latency.yaml
name: pitch_hover_30_gain_check_latency
description: tuned adaptive gains on held-apart draws
mission: ../mission_files/pitch_hover_30.yaml
runs: 30
seed: 12
laws:
  start: {L1: [12, 4, 12, 4, 4, 4], L2: [12, 4, 12, 4, 4, 4]}
  tuner: {L1: [27.8396, 9.2799, 27.8396, 3.7632, 3.7632, 3.7632], L2: [5.7226, 1.9075, 5.7226, 5.517, 5.517, 5.517]}
  halfway: {}                       # the mission's gains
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
  sensor_latency_s: {uniform: [0.0075, 0.010]}
  initial_yaw_deg: {uniform: [-10.0, 10.0]}
