# Hokuyo URG-04LX-UG01 as hokuyo_node publishes it: a laser_node simulator scanner model
# (format and meaning of each key: laser_node.sim.config, the Scanners rows; src/laser_node/sim/scanner.py
# for the noise model). These are the figures of the TurtleBot's two scanners, the simulator's default
# (laser_left, laser_right); test/test_simulator_industrial.py holds them equal to the table's defaults.
description: >
  Hokuyo URG-04LX-UG01 (datasheet: 240 deg, 0.36 deg steps, 100 ms per scan, 20 mm..5.6 m,
  +-30 mm up to 1 m and +-3 % beyond) under hokuyo_node: 682 beams of the 1024-step mirror.
scan_time: 0.1                 # [s] 10 Hz
scan_jitter: 0.001             # [s] std. dev. of each period (a free-running sensor's phase wanders)
angle_min: -2.08621            # [rad] as hokuyo_node reports it
angle_max: 2.09235             # [rad]
angle_increment: 0.00613592    # [rad] 360 deg / 1024
time_increment: 9.765625e-05   # [s] 0.1 s / 1024
range_min: 0.02                # [m]
range_max: 5.6                 # [m]
range_resolution: 0.001        # [m] millimetres
noise_sigma_near: 0.01         # [m] the datasheet's +-30 mm read as 3 sigma
noise_fraction_far: 0.01       # the datasheet's +-3 % read as 3 sigma
noise_near_limit: 1.0          # [m]
error_codes: false             # no return is +inf (hokuyo_node 1.7.8)
error_code_values: [0.0, 0.007, 0.006, 0.015]      # [m] raw SCIP codes, with error_codes: true
error_code_weights: [12699.0, 436.0, 143.0, 62.0]  # their counts in a real URG-04LX bag
