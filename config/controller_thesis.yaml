# controller, profile 'thesis': the regulation of the 2019 CTU thesis, as its documented baseline.
# (In parentheses: the range; a value outside it refuses the node at start, naming it.)
# Units: metres, radians, seconds; fitness in m^2. Every row is one the thesis regulator reads
# (laser_node.controller.ThesisParams, whose defaults these are), or the node's own.
profile: thesis  # (one of 'precise', 'thesis', 'holonomic')
base: differential  # (one of 'differential', 'holonomic') the chassis: the thesis' regulation drives a differential one only
fitness_threshold: 0.01   # [m^2] (> 0.0) the thesis' gate: 10 cm RMS
stale_timeout: 0.35       # [s] (> 0.0) (safety, same in both profiles)
rate: 50.0                # [Hz](> 0.0 and <= 1000.0)
turn_tolerance: 0.02      # [rad] (> 0.0) turn to the goal with a PI to 0.02 rad
turn_kp: 1.2              # [1/s](> 0.0)
turn_ki: 0.3              # [1/s^2] (>= 0.0)
turn_integral_limit: 0.3  # [rad s](>= 0.0)
max_angular_speed: 0.6    # [rad/s](> 0.0)
min_angular_speed: 0.12   # [rad/s](>= 0.0 and < ~max_angular_speed)
drive_speed: 0.07         # [m/s] (> 0.0) then drive at 0.07 m/s, all the way
drive_heading_kp: 0.0     # [1/s] (>= 0.0) straight, no steering while driving
retarget_bearing: 0.1     # [rad] (> 0.0) a new turn when the bearing drifts this far
approach_tolerance: 0.02  # [m] (> 0.0) inside 2 cm ...
fine_speed: 0.02          # [m/s](> 0.0)
fine_tolerance: 0.01      # [m] (> 0.0) ... correct x to 1 cm
final_tolerance: 0.02     # [rad] (> 0.0) then turn to the final angle
autostart_max_time: 180.0 # [s] (> 0.0) with ~autostart: the deadline of the Dock goal sent at start
diagnostic_period: 1.0    # [s] (> 0.0) how often /diagnostics is published (diagnostic_updater reads it too)
