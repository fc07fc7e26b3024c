# controller, profile 'thesis': the regulation of the 2019 CTU thesis, as its documented baseline.
# (In parentheses: the range; a value outside it refuses the node at start, naming it.)
# Units: metres, radians, seconds; fitness in m^2.
profile: thesis  # (one of 'precise', 'thesis')
fitness_threshold: 0.01   # [m^2] (> 0.0) the thesis' gate: 10 cm RMS
stale_timeout: 0.35       # [s] (> 0.0) (safety, same in both profiles)
rate: 50.0                # [Hz](> 0.0 and <= 1000.0)
turn_tolerance: 0.02      # [rad] (> 0.0) turn to the goal with a PI to 0.02 rad
turn_kp: 1.2              # [1/s](> 0.0)
turn_ki: 0.3              # [1/s^2] (>= 0.0)
turn_integral_limit: 0.3  # [rad s](>= 0.0)
odometry_turn_kp: 1.2     # [1/s] (> 0.0) (unused by this profile)
odometry_drive_kp: 2.0    # [1/s] (> 0.0) (unused by this profile)
max_angular_speed: 0.6    # [rad/s](> 0.0)
min_angular_speed: 0.12   # [rad/s](>= 0.0 and < ~max_angular_speed)
drive_speed: 0.07         # [m/s] (> 0.0) then drive at 0.07 m/s
far_drive_speed: 0.07     # [m/s] (> 0.0 and <= 0.3) all the way
slow_distance: 0.3        # [m] (>= 0.0) (no effect: both speeds are the same)
drive_heading_kp: 0.0     # [1/s] (>= 0.0) straight, no steering while driving
retarget_bearing: 0.1     # [rad] (> 0.0) a new turn when the bearing drifts this far
approach_tolerance: 0.02  # [m] (> 0.0) inside 2 cm ...
fine_speed: 0.02          # [m/s](> 0.0)
fine_tolerance: 0.01      # [m] (> 0.0) ... correct x to 1 cm
approach_staging_distance: 0.0  # [m] (>= 0.0) 0: turn to and drive at the goal itself, as the thesis does
approach_corridor: 0.1    # [rad] (>= 0.0 and <= 1.5) (unused by this profile)
max_direct_turn: 0.2      # [rad] (> 0.0 and <= 1.5) (unused by this profile)
backoff_distance: 0.08    # [m] (> 0.0) (unused by this profile)
backoff_speed: 0.04       # [m/s] (> 0.0) (unused by this profile)
max_fine_turn_total: 1.5  # [rad] (> 0.0) (unused by this profile)
turning_centre: [0.0, 0.0]        # [m] the thesis steers base_footprint itself
turning_centre_prior_sigma: 0.01  # [m] (> 0.0) (unused by this profile)
still_measurement_sigma: 0.0007   # [m] (> 0.0) (unused by this profile)
max_turning_centre: 0.05  # [m] (> 0.0) (unused by this profile)
final_tolerance: 0.02     # [rad] (> 0.0) then turn to the final angle
settle_time: 0.3          # [s] (>= 0.0) (unused by this profile)
measure_frames: 10        # (>= 1) (unused by this profile)
max_fine_iterations: 8    # (>= 1) (unused by this profile)
stop_lead_time: 0.05      # [s] (>= 0.0) (unused by this profile)
autostart_max_time: 180.0 # [s] (> 0.0)
diagnostic_period: 1.0    # [s] (> 0.0) how often /diagnostics is published (diagnostic_updater reads it too)
