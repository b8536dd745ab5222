# dualduct tune mission_files/pitch_hover_30.yaml --law pid --runs 8 --seed 7 --budget 30 --campaign campaigns/pitch_hover_30.yaml --start campaigns/tuned/pitch_hover_30_pid_round1.yaml
# cost 6.111 at the start, 3.262 tuned; factors on the starting gains: pos_p x1.33, vel_p x1.49, vel_i x0.53, att_p x0.72, rate_p x0.65, rate_i x1.31
law: pid
pid:
  pos_p: [1.3943, 1.3943, 2.0916]
  vel_p: [1.3374, 1.3374, 1.7834]
  vel_i: [0.4446, 0.4446, 0.667]
  att_p: [4.9052, 2.4526, 3.6789]
  rate_p: [4.1663, 2.0831, 3.1247]
  rate_i: [5.8945, 2.9473, 2.9473]
