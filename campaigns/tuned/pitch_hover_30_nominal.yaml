# dualduct tune mission_files/pitch_hover_30.yaml --law nominal --runs 8 --seed 7 --budget 30 --campaign campaigns/pitch_hover_30.yaml --start campaigns/tuned/pitch_hover_30_nominal.yaml
# the thesis's nominal law alone: no steady-disturbance estimate, no prediction, its own nu filter
# cost 15.785 at the start and at the best of 30 evaluations: the gains below are a local optimum
law: nominal
bias: {gain_per_s2: 0}
predict: false
accel_filter_hz: [20, 10, 20, 5, 5, 5]
L1: [8.7352, 4.3676, 8.7352, 3.9221, 3.9221, 3.9221]
L2: [8.6944, 4.3472, 8.6944, 4.386, 4.386, 4.386]
