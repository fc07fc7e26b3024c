# Hokuyo UST-10LX-class scanner as urg_node publishes it: a laser_node simulator scanner model
# (keys: laser_node.sim.config, Scanners rows).
description: >
  Hokuyo UST-10LX-class. Datasheet figures: 270 deg field of view, 0.25 deg angular resolution
  (1081 beams), 25 ms per scan (40 Hz), 0.06 m to 30 m (10 m guaranteed on dark targets),
  accuracy +-40 mm read as 3 sigma (13 mm) at any range.
scan_time: 0.025               # [s] 40 Hz
scan_jitter: 0.0002            # [s] assumed
angle_min: -2.356194490192345  # [rad] -135 deg
angle_max: 2.356194490192345   # [rad] +135 deg
angle_increment: 0.004363323129985824  # [rad] 0.25 deg
time_increment: 1.736111111111111e-05  # [s] 25 ms / 1440
range_min: 0.06                # [m]
range_max: 30.0                # [m]
range_resolution: 0.001        # [m] millimetres
noise_sigma_near: 0.0133       # [m] +-40 mm as 3 sigma
noise_fraction_far: 0.0        # constant noise over the whole range
noise_near_limit: 30.0         # [m]
error_codes: false             # no return is +inf
error_code_values: [0.0]       # [m] unused without error_codes
error_code_weights: [1.0]
