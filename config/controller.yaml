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
max_angular_speed: 0.6    # [rad/s]
min_angular_speed: 0.06   # [rad/s] smaller turn commands are raised to this: above the wheel dead band (5 mm/s = 0.043 rad/s)
drive_speed: 0.07         # [m/s] approach speed (thesis)
drive_heading_kp: 1.0     # [1/s] steering on the bearing while driving
retarget_bearing: 0.2     # [rad] a bearing error beyond this stops the drive for a new turn
approach_tolerance: 0.02  # [m] distance that ends the approach (thesis: 2 cm)
fine_speed: 0.02          # [m/s] creep speed of the fine moves (above the wheel dead band)
fine_tolerance: 0.0015    # [m] position error that ends the fine stage
max_fine_turn: 0.5        # [rad] the largest turn of a fine correction: turned far at the goal,
                          # the robot sees less of the dock
accept_tolerance: 0.003   # [m] a mostly sideways error this small, which would need a larger
                          # turn to correct, is accepted
final_tolerance: 0.004    # [rad] heading error that ends the final turn (0.23 deg)
settle_time: 0.3          # [s] wait after stopping before a still measurement
measure_frames: 10        # alignments averaged per still measurement
max_fine_iterations: 8    # measure / move rounds before the docking is declared failed
stop_lead_time: 0.05      # [s] odometry moves stop this early: the base's actuation latency
max_docking_time: 180.0   # [s] failed when not docked by then
