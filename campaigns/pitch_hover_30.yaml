# Robustness of the 30 degree pitched hover to the model uncertainty and disturbances a user
# asks about before flying: mass +-15 %, centre of mass off by up to 3 cm, k_T +-10 %, gusts
# up to 4 m/s, sensor latency 0-10 ms (and inertia, fan drag and actuator lags around their
# nominal values). The plant is perturbed; the controller keeps the nominal airframe model.
# Two laws fly every draw: the mission's adaptive law, and the nominal law with the same gains
# (what the adaptation buys). Run: dualduct campaign campaigns/pitch_hover_30.yaml
name: pitch_hover_30
description: pitched hover under plant uncertainty, gusts and sensor latency
mission: ../mission_files/pitch_hover_30.yaml
runs: 200
seed: 2026
laws:
  adaptive: {}                      # the mission's controller block as it is
  nominal: {law: nominal}           # same L1, L2; no robust or adaptive term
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
