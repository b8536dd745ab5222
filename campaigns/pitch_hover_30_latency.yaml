# The loop's latency margin: the nominal plant (only the noise seed varies) with the servo and
# fan lags 20 % slower than the airframe's, flown at sensor latencies of 0 to 40 ms (the SITL's
# latency grid is its 4 ms control period): the largest latency at which every draw passes is
# the margin. Three versions of the mission's law on the same draws:
# * shipped: as in the mission (steady-disturbance estimate, prediction over the measured age);
# * no_prediction: the same without the state prediction;
# * sigma_only: the same gains with neither the estimate nor the prediction, pitch nu
#   low-pass at 10 Hz.
# Run: dualduct campaign campaigns/pitch_hover_30_latency.yaml
name: pitch_hover_30_latency
description: latency margin of the mission's law, with and without prediction
mission: ../mission_files/pitch_hover_30.yaml
runs: 44
seed: 31
laws:
  shipped: {}
  no_prediction: {predict: false}
  sigma_only: {predict: false, bias: {gain_per_s2: 0}, accel_filter_hz: [20, 10, 20, 4, 4, 4]}
parameters:
  sensor_latency_s: {choice: [0.0, 0.004, 0.008, 0.012, 0.016, 0.020, 0.024, 0.028, 0.032, 0.036, 0.040]}
  tilt_time_constant_scale: {value: 1.2}
  thrust_time_constant_scale: {value: 1.2}
