# The three laws on one held-out campaign: the mission's adaptive law (since session 4 the
# sigma-modified estimate; README "Campaigns" keeps the cap-pinned law's figures of session 3
# on these same draws), and the nominal and PID laws with the gains `dualduct tune` found
# (campaigns/tuned/, tuned on 8 draws of seed 7 of the pitch_hover_30 campaign's parameters;
# this campaign's seed 2027 draws other runs).
# The nominal block keeps the nu filter it was tuned with (5 Hz translation, the default then).
# Run: dualduct campaign campaigns/pitch_hover_30_laws.yaml
name: pitch_hover_30_laws
description: adaptive vs tuned nominal vs tuned PID, held out from the tuning draws
mission: ../mission_files/pitch_hover_30.yaml
runs: 1000
seed: 2027
laws:
  adaptive: {}                      # the mission's controller block as it is
  nominal: {law: nominal, accel_filter_hz: [20, 10, 20, 5, 5, 5], L1: [8.7352, 4.3676, 8.7352, 3.9221, 3.9221, 3.9221], L2: [8.6944, 4.3472, 8.6944, 4.386, 4.386, 4.386]}
  pid: {law: pid, pid: {pos_p: [2.2988, 2.2988, 3.4485], vel_p: [1.3374, 1.3374, 1.7834], vel_i: [0.4446, 0.4446, 0.667], att_p: [4.9052, 2.4526, 3.6789], rate_p: [4.1663, 2.0831, 3.1247], rate_i: [5.8945, 2.9473, 2.9473]}}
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
