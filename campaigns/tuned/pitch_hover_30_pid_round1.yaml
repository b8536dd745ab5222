# dualduct tune mission_files/pitch_hover_30.yaml --law pid --runs 8 --seed 7 --budget 30 --campaign campaigns/pitch_hover_30.yaml
# cost 23.151 at the start, 6.111 tuned; factors on the starting gains: pos_p x1.05, vel_p x0.30, vel_i x0.84, att_p x1.70, rate_p x0.80, rate_i x2.24
law: pid
pid:
  pos_p: [1.0501, 1.0501, 1.5752]
  vel_p: [0.8976, 0.8976, 1.1969]
  vel_i: [0.84, 0.84, 1.26]
  att_p: [6.7808, 3.3904, 5.0856]
  rate_p: [6.4268, 3.2134, 4.8201]
  rate_i: [4.4898, 2.2449, 2.2449]
