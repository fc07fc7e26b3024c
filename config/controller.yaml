# controller, profile 'precise' (our default). Units: metres, radians, seconds; fitness in m^2.
# (In parentheses: the range; a value outside it refuses the node at start, naming it.)
# The approach is the thesis' (turn, drive); the fine stage measures standing still, averaged,
# and moves on odometry at creep speed, round after round, until within fine_tolerance.
profile: precise  # (one of 'precise', 'thesis')
fitness_threshold: 0.0001 # [m^2] (> 0.0) no motion while the Target's fitness is above it (1 cm RMS)
stale_timeout: 0.35       # [s] (> 0.0) a Target older than this stops the robot (zero Twist)
rate: 50.0                # [Hz] (> 0.0 and <= 1000.0) control loop
turn_tolerance: 0.02      # [rad] (> 0.0) bearing error that ends the turn to the goal
turn_kp: 1.2              # [1/s] (> 0.0) PI on the angle
turn_ki: 0.3              # [1/s^2] (>= 0.0)
turn_integral_limit: 0.3  # [rad s] (>= 0.0) anti-windup
max_angular_speed: 0.6    # [rad/s] (> 0.0)
min_angular_speed: 0.06   # [rad/s] (>= 0.0 and < ~max_angular_speed) smaller turn commands are raised to this: above the wheel dead band (5 mm/s = 0.043 rad/s)
drive_speed: 0.07         # [m/s] (> 0.0) approach speed (thesis)
drive_heading_kp: 1.0     # [1/s] (>= 0.0) steering on the bearing while driving
retarget_bearing: 0.2     # [rad] (> 0.0) a bearing error beyond this stops the drive for a new turn
approach_tolerance: 0.02  # [m] (> 0.0) distance that ends the approach (thesis: 2 cm)
fine_speed: 0.02          # [m/s] (> 0.0) creep speed of the fine moves (above the wheel dead band)
fine_tolerance: 0.0015    # [m] (> 0.0) position error that ends the fine stage
max_fine_turn: 0.5        # [rad] (> 0.0 and <= pi) the largest turn of a fine correction: turned far at the goal,
                          # the robot sees less of the dock
accept_tolerance: 0.003   # [m] (> 0.0) a mostly sideways error this small, which would need a larger
                          # turn to correct, is accepted
final_tolerance: 0.004    # [rad] (> 0.0) heading error that ends the final turn (0.23 deg)
settle_time: 0.3          # [s] (>= 0.0) wait after stopping before a still measurement
measure_frames: 10        # (>= 1) alignments averaged per still measurement
max_fine_iterations: 8    # (>= 1) measure / move rounds before the docking is declared failed
stop_lead_time: 0.05      # [s] (>= 0.0) odometry moves stop this early: the base's actuation latency
max_docking_time: 180.0   # [s] (> 0.0) failed when not docked by then
