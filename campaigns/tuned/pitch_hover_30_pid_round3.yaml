# dualduct tune mission_files/pitch_hover_30.yaml --law pid --runs 8 --seed 7 --budget 30 --campaign campaigns/pitch_hover_30.yaml --start campaigns/tuned/pitch_hover_30_pid_round2.yaml
# round 3, after the PID's ground reset (session 5): the round-2 gains cost 6.30 on these draws with it (3.26 before)
# cost 6.295 at the start, 4.002 tuned; factors on the starting gains: pos_p x1.65, vel_p x1.00, vel_i x1.00, att_p x1.00, rate_p x1.00, rate_i x1.00
law: pid
pid:
  pos_p: [2.2988, 2.2988, 3.4485]
  vel_p: [1.3374, 1.3374, 1.7834]
  vel_i: [0.4446, 0.4446, 0.667]
  att_p: [4.9052, 2.4526, 3.6789]
  rate_p: [4.1663, 2.0831, 3.1247]
  rate_i: [5.8945, 2.9473, 2.9473]
