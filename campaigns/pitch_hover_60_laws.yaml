# The held-out perturbations of pitch_hover_30_laws.yaml (same parameters, same seed) on
# the 60 deg pitched hover: the mission's adaptive law against the PID tuned on the 30 deg hover
# (campaigns/tuned/pitch_hover_30_pid.yaml, 8 draws of seed 7). Fewer draws than the 30 deg
# campaign (time). Run: dualduct campaign campaigns/pitch_hover_60_laws.yaml
name: pitch_hover_60_laws
description: adaptive vs tuned PID on the 60 deg pitched hover, held out from the tuning draws
mission: ../mission_files/pitch_hover_60.yaml
runs: 50
seed: 2027
laws:
  adaptive: {}                      # the mission's controller block as it is
  pid: {law: pid, pid: {pos_p: [2.7036, 2.7036, 4.0558], vel_p: [1.1462, 1.1462, 1.5284], vel_i: [0.581, 0.581, 0.8716], att_p: [5.0998, 2.5499, 3.8249], rate_p: [4.0577, 2.0288, 3.0433], rate_i: [5.5764, 2.7882, 2.7882]}}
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
