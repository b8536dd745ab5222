# Default dual-duct airframe: thesis Table 1 mass and inertia, pivots on the lateral axis
# through the centre of mass (s = h = 0) so a pitched hover needs only a few newtons of trim.
# Values marked ASSUMED are not in the thesis.
name: default
mass_kg: 6.5                 # thesis Table 1
gravity_m_s2: 9.8            # thesis Table 1
inertia_kg_m2:
  ixx: 0.204                 # thesis Table 1
  iyy: 0.296                 # thesis Table 1
  izz: 0.249                 # thesis Table 1
geometry_m:
  l: 0.675                   # thesis Table 1, half distance between duct pivots
  s: 0.0                     # ASSUMED: pivots on the lateral axis through the CoM (Table 1: 0.10)
  h: 0.0                     # ASSUMED: pivots level with the CoM (Table 1: 0.8)
  gear_half_width: 0.675     # ASSUMED: feet at (+-w, +-w) in the body's x-y plane, under the
                             # pivots (default l); the ground's support moment is N w at most
fan:
  drag_torque_ratio_m: 0.02        # ASSUMED: c, drag torque [N m] per newton of thrust
  thrust_coefficient_n_s2: 9.0e-5  # ASSUMED: k_T, T = k_T w^2 (about 580 rad/s at 30 N)
  rotor_inertia_kg_m2: 5.0e-4      # ASSUMED: I_r, fan rotor about its spin axis
  duct_inertia_kg_m2: 0.02         # ASSUMED: I_d, duct about its tilt axes
actuators:
  thrust_n:                  # ASSUMED: per duct
    min: 0.0
    max: 60.0                # about 1.9x hover thrust for two ducts
    time_constant_s: 0.05    # fan spin-up lag
  alpha:                     # longitudinal tilt, positive tilts thrust forward
    min_deg: -100.0
    max_deg: 100.0
    rate_deg_s: 300.0        # ASSUMED: tilt servo slew rate
    time_constant_s: 0.03    # ASSUMED: tilt servo lag
  beta:                      # lateral tilt, positive tilts thrust to the left
    min_deg: -60.0
    max_deg: 60.0
    rate_deg_s: 300.0
    time_constant_s: 0.03
# PWM outputs for real flight controllers (RC override / servo outputs): thrust 0 at pwm_min,
# tilts centred at pwm_trim.
outputs:
  - {function: T1, channel: 1, pwm_min: 1000, pwm_max: 2000, pwm_trim: 1000}
  - {function: T2, channel: 2, pwm_min: 1000, pwm_max: 2000, pwm_trim: 1000}
  - {function: alpha1, channel: 3, pwm_min: 1000, pwm_max: 2000, pwm_trim: 1500}
  - {function: alpha2, channel: 4, pwm_min: 1000, pwm_max: 2000, pwm_trim: 1500}
  - {function: beta1, channel: 5, pwm_min: 1000, pwm_max: 2000, pwm_trim: 1500}
  - {function: beta2, channel: 6, pwm_min: 1000, pwm_max: 2000, pwm_trim: 1500}
