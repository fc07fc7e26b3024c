# controller, profile 'thesis': the regulation of the 2019 CTU thesis, as its documented baseline.
# Units: metres, radians, seconds; fitness in m^2.
profile: thesis
fitness_threshold: 0.01   # [m^2] the thesis' gate: 10 cm RMS
stale_timeout: 0.35       # [s] (safety, same in both profiles)
rate: 50.0                # [Hz]
turn_tolerance: 0.02      # [rad] turn to the goal with a PI to 0.02 rad
turn_kp: 1.2              # [1/s]
turn_ki: 0.3              # [1/s^2]
turn_integral_limit: 0.3  # [rad s]
odometry_turn_kp: 1.2     # [1/s] (unused by this profile)
max_angular_speed: 0.6    # [rad/s]
min_angular_speed: 0.12   # [rad/s]
drive_speed: 0.07         # [m/s] then drive at 0.07 m/s
far_drive_speed: 0.07     # [m/s] all the way
slow_distance: 0.3        # [m] (no effect: both speeds are the same)
drive_heading_kp: 0.0     # [1/s] straight, no steering while driving
retarget_bearing: 0.1     # [rad] a new turn when the bearing drifts this far
approach_tolerance: 0.02  # [m] inside 2 cm ...
fine_speed: 0.02          # [m/s]
fine_tolerance: 0.01      # [m] ... correct x to 1 cm
approach_staging_distance: 0.0  # [m] 0: turn to and drive at the goal itself, as the thesis does
approach_corridor: 0.1    # [rad] (unused by this profile)
max_direct_turn: 0.2      # [rad] (unused by this profile)
backoff_distance: 0.08    # [m] (unused by this profile)
backoff_speed: 0.04       # [m/s] (unused by this profile)
max_fine_turn_total: 1.5  # [rad] (unused by this profile)
turning_centre: [0.0, 0.0]        # [m] the thesis steers base_footprint itself
turning_centre_prior_sigma: 0.01  # [m] (unused by this profile)
still_measurement_sigma: 0.0007   # [m] (unused by this profile)
max_turning_centre: 0.05  # [m] (unused by this profile)
final_tolerance: 0.02     # [rad] then turn to the final angle
settle_time: 0.3          # [s] (unused by this profile)
measure_frames: 10        # (unused by this profile)
max_fine_iterations: 8    # (unused by this profile)
stop_lead_time: 0.05      # [s] (unused by this profile)
max_docking_time: 180.0   # [s]
