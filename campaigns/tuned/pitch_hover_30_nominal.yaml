# dualduct tune mission_files/pitch_hover_30.yaml --law nominal --runs 8 --seed 7 --budget 30 --campaign campaigns/pitch_hover_30.yaml
# cost 16.681 at the start, 15.784 tuned; factors on the starting gains: L1_rotation x1.09, L1_translation x0.98, L2_rotation x1.09, L2_translation x1.10
law: nominal
L1: [8.7352, 4.3676, 8.7352, 3.9221, 3.9221, 3.9221]
L2: [8.6944, 4.3472, 8.6944, 4.386, 4.386, 4.386]
