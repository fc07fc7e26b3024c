# SICK S300-class safety laser scanner (S300 Standard / Expert measurement data, as sick_scan-style
# drivers publish it): a laser_node simulator scanner model (keys: laser_node.sim.config, Scanners rows).
description: >
  SICK S300-class safety scanner. Datasheet figures: 270 deg field of view, 0.5 deg angular
  resolution (541 beams), 40 ms scan cycle (25 Hz), distances in 1 cm steps, up to ~29 m of
  measurement data (the protective field itself is shorter). The range noise is not a datasheet
  figure: a 1 cm standard deviation over the whole range is assumed (of the order of the URG-04LX's).
scan_time: 0.04                # [s] 40 ms scan cycle
scan_jitter: 0.0002            # [s] assumed: a safety scanner's cycle is steadier than the URG's
angle_min: -2.356194490192345  # [rad] -135 deg
angle_max: 2.356194490192345   # [rad] +135 deg
angle_increment: 0.008726646259971648  # [rad] 0.5 deg
time_increment: 5.555555555555556e-05  # [s] 40 ms / 720 (the mirror turns once per cycle)
range_min: 0.1                 # [m]
range_max: 29.0                # [m]
range_resolution: 0.01         # [m] 1 cm
noise_sigma_near: 0.01         # [m] assumed (see description)
noise_fraction_far: 0.0        # constant noise over the whole range
noise_near_limit: 29.0         # [m]
error_codes: false             # no return is +inf
error_code_values: [0.0]       # [m] unused without error_codes
error_code_weights: [1.0]
