# dualduct tune mission_files/pitch_hover_30.yaml --law pid --runs 8 --seed 7 --budget 30 --campaign campaigns/pitch_hover_30.yaml --start campaigns/tuned/pitch_hover_30_pid_round3.yaml
# tuned with the steady-disturbance estimate, prediction and filters of the mission in place (the PID uses none of them)
# cost 3.255 at the start, 3.116 tuned; factors on the starting gains: pos_p x1.18, vel_p x0.86, vel_i x1.31, att_p x1.04, rate_p x0.97, rate_i x0.95
law: pid
pid:
  pos_p: [2.7036, 2.7036, 4.0558]
  vel_p: [1.1462, 1.1462, 1.5284]
  vel_i: [0.581, 0.581, 0.8716]
  att_p: [5.0998, 2.5499, 3.8249]
  rate_p: [4.0577, 2.0288, 3.0433]
  rate_i: [5.5764, 2.7882, 2.7882]
