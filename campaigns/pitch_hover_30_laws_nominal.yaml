# The tuned nominal law (campaigns/tuned/pitch_hover_30_nominal.yaml) on the held-out draws of
# pitch_hover_30_laws.yaml (same parameters, same seed): no steady-disturbance estimate and no
# prediction (the law as tuned), the nu filter it was tuned with (5 Hz translation).
# Run: dualduct campaign campaigns/pitch_hover_30_laws_nominal.yaml
name: pitch_hover_30_laws_nominal
description: the tuned nominal law on the draws of pitch_hover_30_laws
mission: ../mission_files/pitch_hover_30.yaml
runs: 1000
seed: 2027
laws:
  nominal: {law: nominal, bias: {gain_per_s2: 0}, predict: false, accel_filter_hz: [20, 10, 20, 5, 5, 5], L1: [8.7352, 4.3676, 8.7352, 3.9221, 3.9221, 3.9221], L2: [8.6944, 4.3472, 8.6944, 4.386, 4.386, 4.386]}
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
