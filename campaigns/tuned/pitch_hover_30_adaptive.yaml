# dualduct tune mission_files/pitch_hover_30.yaml --law adaptive --runs 8 --seed 7 --budget 20 --campaign campaigns/pitch_hover_30.yaml
# from the mission's gains (L1 = L2 = [12, 4, 12, 4, 4, 4]) with the steady-disturbance estimate,
# the prediction and the 3 Hz pitch low-pass: cost 0.481 at the start, 0.417 at the best
# (evaluation 18: L1_rotation x3.14, L1_translation x0.72, L2_rotation x0.20,
# L2_translation x1.72; one of its 8 draws failed). Evaluation 13 (cost 0.426, all 8 passed:
# L1_rotation x2.32, L1_translation x0.94, L2_rotation x0.48, L2_translation x1.38) lost 3 of
# 24 draws at 7.5-10 ms latency to a tilt oscillation on a held-apart check (seed 12, no
# tuning draw); halfway to it in log scale lost none and is what the missions fly (below).
law: adaptive
L1: [18.3, 6.1, 18.3, 3.9, 3.9, 3.9]
L2: [8.3, 2.76, 8.3, 4.7, 4.7, 4.7]
