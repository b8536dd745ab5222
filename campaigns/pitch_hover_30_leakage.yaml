# Does the adaptive estimate track the disturbance it estimates, up and down? The mission's
# sigma-modified law (leakage_factor 2) against the law it replaced, pinned at its cap (no leakage,
# the thesis's (4.49), with its delta floor and gamma) on the same draws: a disturbance
# of drawn size, constant or 1 rad/s, turned on in the take-off's last seconds and off in the
# middle of the scored hold. Rows carry the bound |M^-1 d|_j and the estimate while it acts and
# after (harness/campaign/adaptation.py); summary.json's "adaptation" holds the ratios.
# no_leakage isolates the leakage: the mission's gamma and boundary layer without it.
# The plant is nominal apart from its sensor noise: model error is not in the bound.
# Run: dualduct campaign campaigns/pitch_hover_30_leakage.yaml
name: pitch_hover_30_leakage
description: sigma leakage vs the cap-pinned estimate against a disturbance that stops
mission: ../mission_files/pitch_hover_30.yaml
runs: 200
seed: 4049
# every law without the steady-disturbance estimate (controller: bias), which would take the
# constant part of the disturbance this campaign measures the adaptive estimate against
laws:
  sigma: {bias: {gain_per_s2: 0}}             # the mission's adaptive block as it is
  capped: {bias: {gain_per_s2: 0}, adaptive: {leakage: none, leakage_factor: null, delta_floor: 0.02, gamma: 5.0}}  # the law shipped before
  no_leakage: {bias: {gain_per_s2: 0}, adaptive: {leakage: none, leakage_factor: null}}  # the mission's law, leakage off
parameters:
  disturbance_torque_n_m: {uniform: [0.0, 0.15]}  # N m, every body axis (2 x roll bound < rho_max 3)
  disturbance_force_n: {uniform: [0.0, 6.0]}      # N, every NED axis (2 x 0.92 m/s^2 < rho_max 2)
  disturbance_frequency_rad_s: {choice: [0.0, 1.0]}  # constant, or the thesis's 1 rad/s
  disturbance_phase_deg: {value: 90.0}            # cos: the constant is its amplitude
  disturbance_start_s: {uniform: [7.0, 9.0]}      # s, after lift-off, before the hold
  disturbance_stop_s: {uniform: [22.0, 25.0]}     # s, 8-11 s into the scored hold's 20 s
