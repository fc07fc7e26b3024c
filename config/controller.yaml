# controller, profile 'precise' (our default). Units: metres, radians, seconds; fitness in m^2.
# The approach is the thesis' (turn, drive); the fine stage measures standing still, averaged,
# and moves on odometry at creep speed, round after round, until within fine_tolerance.
profile: precise
fitness_threshold: 0.0001 # [m^2] no motion while the Target's fitness is above it (1 cm RMS)
stale_timeout: 0.35       # [s] a Target older than this stops the robot (zero Twist)
rate: 50.0                # [Hz] control loop
turn_tolerance: 0.02      # [rad] bearing error that ends the turn to the goal
turn_kp: 1.2              # [1/s] PI on the angle
turn_ki: 0.3              # [1/s^2]
turn_integral_limit: 0.3  # [rad s] anti-windup
odometry_turn_kp: 3.0     # [1/s] the fine stage's turns on odometry (no laser latency to wait for)
max_angular_speed: 0.6    # [rad/s]
min_angular_speed: 0.06   # [rad/s] smaller turn commands are raised to this: above the wheel dead band (5 mm/s = 0.043 rad/s)
drive_speed: 0.07         # [m/s] approach speed within slow_distance of where it aims (thesis)
far_drive_speed: 0.15     # [m/s] approach speed farther out (motion skew of the clouds is then
                          # ~1.5 cm per sweep; the fit stays under the gate and latency is bridged
                          # by odometry)
slow_distance: 0.3        # [m] where the approach slows to drive_speed
drive_heading_kp: 1.0     # [1/s] steering on the bearing while driving
retarget_bearing: 0.2     # [rad] a bearing error beyond this stops the drive for a new turn
approach_tolerance: 0.02  # [m] distance that ends the approach (thesis: 2 cm)
fine_speed: 0.02          # [m/s] creep speed of the fine moves (above the wheel dead band)
fine_tolerance: 0.0015    # [m] position error that ends the fine stage
approach_staging_distance: 0.25  # [m] a robot outside the corridor first drives to the dock's axis this far
                          # behind the goal and turns there: it arrives along the axis, and the final
                          # turn (which costs position) is small
approach_corridor: 0.05   # [rad] half-angle, seen from the goal, of the corridor along its axis
max_direct_turn: 0.2      # [rad] a fine correction whose straight line needs a larger turn backs off
                          # along the dock axis and comes in again instead (turned far at the goal,
                          # the robot sees less of the dock, and each turn costs position)
backoff_distance: 0.08    # [m] how far behind the goal a back-off goes
backoff_speed: 0.04       # [m/s] speed of the back-off and of fine moves longer than approach_tolerance
max_fine_turn_total: 1.5  # [rad] turn budget of the fine stage; beyond it, it gives up at the goal heading
turning_centre: [0.0, 0.0]        # [m] prior of the point the base turns about, in base_footprint
turning_centre_prior_sigma: 0.01  # [m] 1 sigma of that prior; each still measurement refines it
still_measurement_sigma: 0.0007   # [m] 1 sigma of a still measurement (averaged alignments)
max_turning_centre: 0.05  # [m] an estimate farther than this from base_footprint is refused
final_tolerance: 0.004    # [rad] heading error that ends the final turn (0.23 deg)
settle_time: 0.3          # [s] wait after stopping before a still measurement
measure_frames: 10        # alignments averaged per still measurement
max_fine_iterations: 8    # measure / move rounds before the docking is declared failed
stop_lead_time: 0.05      # [s] odometry moves stop this early: the base's actuation latency
max_docking_time: 180.0   # [s] failed when not docked by then
