# controller, profile 'holonomic': a holonomic base (mecanum, omni wheels) that obeys linear.y.
# (In parentheses: the range; a value outside it refuses the node at start, naming it.)
# Units: metres, radians, seconds; fitness in m^2. The approach moves in x, y and yaw at once onto the goal,
# wherever it lies (no turn first, no staging point); the fine stage is the precise profile's (measure still,
# averaged, then move on odometry), each correction one straight move in x, y and yaw together.
# Every row is one the holonomic regulator reads (laser_node.controller.HolonomicParams, whose defaults
# these are), or the node's own; the docking service's rows are config/controller.yaml's.
profile: holonomic  # (one of 'precise', 'thesis', 'holonomic')
base: holonomic     # (one of 'differential', 'holonomic') the chassis: this profile drives a holonomic one only
fitness_threshold: 0.0001 # [m^2] (> 0.0) no motion while the Target's fitness is above it (1 cm RMS)
stale_timeout: 0.35       # [s] (> 0.0) a Target older than this stops the robot (zero Twist)
rate: 50.0                # [Hz] (> 0.0 and <= 1000.0) control loop
marker_rate: 2.0          # [Hz] (> 0.0 and <= 30.0) ~markers for rviz: goal, staging pose, dock outline, state
turn_tolerance: 0.02      # [rad] (> 0.0) heading error that, with the position within approach_tolerance,
                          # ends the approach
turn_kp: 1.2              # [1/s] (> 0.0) the approach's turn rate per radian of heading error within turn_tolerance;
                          # outside it the turn brakes on half of angular_acceleration onto turn_kp x turn_tolerance
turn_ki: 0.3              # [1/s^2] (>= 0.0) not read: no PI turn in this profile
turn_integral_limit: 0.3  # [rad s] (>= 0.0) not read
drive_heading_kp: 1.0     # [1/s] (>= 0.0) not read: the approach aims its line, it does not steer onto it
retarget_bearing: 0.2     # [rad] (> 0.0) not read: no turn first, so none to go back to
max_angular_speed: 0.6    # [rad/s] (> 0.0) fastest turn
min_angular_speed: 0.03   # [rad/s] (>= 0.0 and < ~max_angular_speed) smaller turn commands are raised to this: above
                          # the mecanum wheels' dead band (5 mm/s at the lever (track + wheelbase) / 2 = 0.23 m: 0.022
                          # rad/s); lower than a differential base's, so the last tenths of a degree do not overshoot
drive_speed: 0.07         # [m/s] (> 0.0) approach speed at approach_tolerance: the end of its braking curve (on half
                          # of linear_acceleration; the other half is the ramp's margin for the base's latency)
far_drive_speed: 0.3      # [m/s] (> 0.0 and <= 0.3) fastest approach: a mecanum AGV drives 0.3-1 m/s near a station;
                          # the bound is the precise profile's (stopping within 0.5 s of a dead scanner)
slow_distance: 0.2        # [m] (>= 0.0) not read: the approach slows on its braking curve, not in proportion
max_lateral_speed: 0.3    # [m/s] (> 0.0 and <= 0.3) fastest sideways (linear.y); a line needing more is driven
                          # slower along the same line
linear_acceleration: 0.5  # [m/s^2] (> 0.0) the approach changes its speed at most this fast (x and y together; at or
                          # below the base's: a mecanum AGV ~0.5 m/s^2) and brakes on half of it
angular_acceleration: 1.5 # [rad/s^2] (> 0.0) and its turn rate
approach_tolerance: 0.03  # [m] (> 0.0) distance that ends the approach (with turn_tolerance)
fine_speed: 0.04          # [m/s] (> 0.0) creep speed of the fine moves (above the wheel dead band)
long_fine_speed: 0.1      # [m/s] (> 0.0) speed of fine moves longer than approach_tolerance
fine_tolerance: 0.001     # [m] (> 0.0) position error that ends the fine stage
final_tolerance: 0.001    # [rad] (> 0.0) heading error that ends it (0.06 deg: the x, y and yaw moves reach it
                          # without the cost in position a differential final turn has)
odometry_turn_kp: 4.0     # [1/s] (> 0.0) the fine stage's turns on odometry (no laser latency to wait for)
odometry_drive_kp: 4.0    # [1/s] (> 0.0) and its straight moves, slowing into the pose (at least fine_speed / 2)
max_fine_turn_total: 1.5  # [rad] (> 0.0) turn budget of the fine stage; beyond it, it gives up at the goal heading
turning_centre: [0.0, 0.0]        # [m] prior of the point the base turns about, in base_footprint
turning_centre_prior_sigma: 0.01  # [m] (> 0.0) 1 sigma of that prior; each still measurement refines it
still_measurement_sigma: 0.0007   # [m] (> 0.0) 1 sigma of a still measurement (averaged alignments)
max_turning_centre: 0.05  # [m] (> 0.0) an estimate farther than this from base_footprint is refused
settle_time: 0.2          # [s] (>= 0.0) wait after stopping before a still measurement
measure_frames: 6         # (>= 1) alignments averaged per still measurement: 0.6 s of a 10 Hz scanner; their mean is
                          # well inside the tolerances (bench/results_holonomic.md: within 0.9 mm and 0.06 deg)
max_fine_iterations: 8    # (>= 1) measure / move rounds before the docking is declared failed
stop_lead_time: 0.05      # [s] (>= 0.0) odometry moves stop this early: the base's actuation latency
autostart_max_time: 180.0 # [s] (> 0.0) with ~autostart: the deadline of the Dock goal sent at start
diagnostic_period: 1.0    # [s] (> 0.0) how often /diagnostics is published (diagnostic_updater reads it too)
