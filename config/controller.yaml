# controller, profile 'precise' (our default). Units: metres, radians, seconds; fitness in m^2.
# (In parentheses: the range; a value outside it refuses the node at start, naming it.)
# The approach is the thesis' (turn, drive); the fine stage measures standing still, averaged,
# and moves on odometry at creep speed, round after round, until within fine_tolerance.
profile: precise  # (one of 'precise', 'thesis', 'holonomic')
base: differential  # (one of 'differential', 'holonomic') the chassis (a holonomic one obeys linear.y; this profile leaves it 0, the holonomic profile uses it)
fitness_threshold: 0.0001 # [m^2] (> 0.0) no motion while the Target's fitness is above it (1 cm RMS)
stale_timeout: 0.35       # [s] (> 0.0) a Target older than this stops the robot (zero Twist)
rate: 50.0                # [Hz] (> 0.0 and <= 1000.0) control loop
marker_rate: 2.0          # [Hz] (> 0.0 and <= 30.0) ~markers for rviz: goal, staging pose, dock outline, state
turn_tolerance: 0.02      # [rad] (> 0.0) bearing error that ends the turn to the goal
turn_kp: 1.2              # [1/s] (> 0.0) PI on the angle (2.0 overshoots the turn towards the staging
                          # point by ~15 deg: the base's latency and deceleration)
turn_ki: 0.3              # [1/s^2] (>= 0.0)
turn_integral_limit: 0.3  # [rad s] (>= 0.0) anti-windup
odometry_turn_kp: 4.0     # [1/s] (> 0.0) the fine stage's turns on odometry (no laser latency to wait for)
odometry_drive_kp: 4.0    # [1/s] (> 0.0) and its straight moves, slowing into the point (at least fine_speed / 2)
max_angular_speed: 0.6    # [rad/s](> 0.0)
min_angular_speed: 0.06   # [rad/s] (>= 0.0 and < ~max_angular_speed) smaller turn commands are raised to this: above the wheel dead band (5 mm/s = 0.043 rad/s)
drive_speed: 0.07         # [m/s] (> 0.0) approach speed within slow_distance of where it aims (thesis; faster,
                          # the bearing to the staging point swings as the robot nears it and the turn
                          # there overshoots: 0.12 m/s turned 70 deg from the goal heading, 0.07 63)
far_drive_speed: 0.2      # [m/s] (> 0.0 and <= 0.3) approach speed farther out (TurtleBot 2: 0.7 top). Bounded
                          # by stopping: a dead scanner is known ~single_timeout after its last scan, plus the
                          # aligner and the control (~0.2 s on a loaded machine), the base brakes at ~1 m/s^2
                          # after 0.04 s, and the robot must be at rest within 0.5 s: faster, it is not. Motion
                          # skew of the clouds is ~1.4 cm over a 240 deg sweep, under the gate; the aligner
                          # calls goal motion faster than 0.3 m/s a jump
slow_distance: 0.2        # [m] (>= 0.0) where the approach begins to slow, in proportion to the distance
                          # left, down to drive_speed (it arrives sooner than with a step down to drive_speed)
drive_heading_kp: 1.0     # [1/s] (>= 0.0) steering on the bearing while driving
retarget_bearing: 0.2     # [rad] (> 0.0) a bearing error beyond this stops the drive for a new turn
approach_tolerance: 0.03  # [m] (> 0.0) distance that ends the approach (thesis: 2 cm; 3 cm: the few mm the
                          # moving estimate is off sideways need a smaller turn, not a back-off)
fine_speed: 0.04          # [m/s] (> 0.0) creep speed of the fine moves (above the wheel dead band)
fine_tolerance: 0.001     # [m] (> 0.0) position error that ends the fine stage (a still measurement
                          # averages 10 alignments, ~0.3 mm 1-sigma; the docking target is 1 mm mean, 2 mm max)
approach_staging_distance: 0.25  # [m] (>= 0.0) a robot outside the corridor first drives to the dock's axis this far
                          # behind the goal and turns there: it arrives along the axis, and the final
                          # turn (which costs position) is small
approach_corridor: 0.05   # [rad] (>= 0.0 and <= 1.5) half-angle, seen from the goal, of the corridor along its axis
max_direct_turn: 0.2      # [rad] (> 0.0 and <= 1.5) a fine correction whose straight line needs a larger turn backs off
                          # along the dock axis and comes in again instead (turned far at the goal,
                          # the robot sees less of the dock, and each turn costs position)
backoff_distance: 0.06    # [m] (> 0.0) how far behind the goal a back-off goes (6 cm at 11 deg corrects 1 cm sideways)
backoff_speed: 0.1        # [m/s] (> 0.0) speed of the back-off and of fine moves longer than approach_tolerance
max_fine_turn_total: 1.5  # [rad] (> 0.0) turn budget of the fine stage; beyond it, it gives up at the goal heading
turning_centre: [0.0, 0.0]        # [m] prior of the point the base turns about, in base_footprint
turning_centre_prior_sigma: 0.01  # [m] (> 0.0) 1 sigma of that prior; each still measurement refines it
still_measurement_sigma: 0.0007   # [m] (> 0.0) 1 sigma of a still measurement (averaged alignments)
max_turning_centre: 0.05  # [m] (> 0.0) an estimate farther than this from base_footprint is refused
final_tolerance: 0.003    # [rad] (> 0.0) heading error that ends the final turn (0.17 deg, inside the 0.3 deg target)
settle_time: 0.2          # [s] (>= 0.0) wait after stopping before a still measurement (the moves end at
                          # rest on odometry; 0.2 s covers the 0.04 s latency and the frame's sway)
measure_frames: 10        # (>= 1) alignments averaged per still measurement
max_fine_iterations: 8    # (>= 1) measure / move rounds before the docking is declared failed
stop_lead_time: 0.05      # [s] (>= 0.0) odometry moves stop this early: the base's actuation latency
autostart_max_time: 180.0 # [s] (> 0.0) with ~autostart: the deadline of the Dock goal sent at start
diagnostic_period: 1.0    # [s] (> 0.0) how often /diagnostics is published (diagnostic_updater reads it too)

# ---------------------------------------------------------------- the docking service (laser_node.docking)
# Dock / Undock / Teach goals (action/*.action); the autostart goal is a Dock goal too.
teach_scans: 100          # (>= 10) scan pairs Teach averages when its goal gives none
# Teach pairs, averages and cuts its reference as the calibration does (keep these equal to config/calibration.yaml's
# rows of the same name): a reference taught with other settings is not the calibration's.
teach:
  pair_slop: 0.06         # [s] (> 0.0) scans further apart in time are not paired (pairs only: Teach averages both)
  scene_change: 0.003     # [m] (> 0.0) a beam whose mean moved by more than this and 3 sigma of its scatter has moved
  scene_change_share: 0.1 # (> 0.0 and <= 1.0) more than this share of moved beams: the scene changed, Teach refuses
  reference_radius: 0.8   # [m] (> 0.0) the reference keeps points closer than this to the robot centre
  self_filter_radius: 0.2 # [m] (>= 0.0 and < ~teach/reference_radius) closer points are the robot's own body
  min_dock_points: 100    # (>= 1) refused when a scanner sees fewer points within reference_radius
max_retries: 3            # (>= 0) attempts after the first, each from the staging pose
acquire_timeout: 10.0     # [s] (> 0.0) a trusted fit must come this soon after an attempt starts
lost_timeout: 1.0         # [s] (> 0.0) no trusted Target this long while docking: the dock is lost
                          # (the robot stands still until it is back)
lost_wait: 10.0           # [s] (> 0.0) a lost dock not back within this fails the goal (LOST); back, it costs a retry
approach_timeout: 60.0    # [s] (> 0.0) turning and driving to the fine stage at most
fine_timeout: 60.0        # [s] (> 0.0) the fine stage at most
final_turn_timeout: 20.0  # [s] (> 0.0) the final turn at most
backoff_timeout: 30.0     # [s] (> 0.0) a back-off to the staging pose at most
max_docking_time: 240.0   # [s] (> 0.0) a Dock goal's deadline when it gives none (max_time 0)
staging_distance: 0.5     # [m] (>= 0.05 and <= 1.5) retries, and a navigating goal, start this far out from the
                          # goal, on the dock axis, on the side away from the dock (dock_side)
dock_side: front          # (one of 'front', 'rear') the robot's side that meets the dock: front (the TurtleBot
                          # drives onto it: staging and Undock lie behind the goal) or rear (it backs onto it:
                          # they lie ahead of the goal; config/controller_industrial.yaml)
undock_distance: 0.5      # [m] (>= 0.05 and <= 1.5) Undock drives this far out when the goal gives none
retreat_speed: 0.1        # [m/s] (> 0.0 and <= 0.3) backing off and undocking (backwards: slow)
retreat_turn_speed: 0.5   # [rad/s] (> 0.0 and <= 1.5) turns of a back-off
retreat_kp: 2.0           # [1/s] (> 0.0) gain of the back-off moves on odometry
retreat_tolerance: 0.01   # [m] (> 0.0) a back-off move ends this close
retreat_turn_tolerance: 0.03  # [rad] (> 0.0) a back-off turn ends this close
docked_distance: 0.002    # [m] (> 0.0 and < ~surely_undocked) a still measurement this close to the goal is
                          # docked (Dock succeeds with no motion; Undock refuses farther)
docked_angle: 0.01        # [rad] (> 0.0) and this close to its heading
undock_max_distance: 0.05 # [m] (> 0.0) Undock refuses a robot farther than this from the goal
still_frames: 10          # (>= 1) trusted Targets averaged for the already-docked measurement (1 s at 10 Hz)
surely_undocked: 0.02     # [m] (> 0.0) one trusted Target this far from the goal ends the already-docked
                          # measurement at once (one frame is ~1 mm off): the approach starts 1 s sooner
obstacle_wait: 10.0       # [s] (>= 0.0) something in the path this long fails the goal (OBSTRUCTED)
path_half_width: 0.22     # [m] (> 0.0) the path's half width: the TurtleBot 2's radius (0.177 m) and a margin
turning_radius: 0.18      # [m] (>= 0.0) turning in place, the body sweeps the disc this far about base_footprint
                          # (the path then): its farthest point (the TurtleBot 2, round, sweeps nothing new; a 2 x 1 m
                          # base: 1.12 m). The combiner's self filter drops the TurtleBot's own returns within 0.2 m
obstacle_distance: 0.03   # [m] (> 0.0) a live point farther than this from the aligned reference is not the dock
obstacle_points: 3        # (>= 1) so many such points in the path are an obstacle (fewer: noise)
# Docks on the map: Teach stores the dock's pose in ~map_frame when TF has ~map_frame -> ~base_frame; a Dock
# goal with navigate_to_staging_pose sends the staging pose (~staging_distance in front of it) to move_base.
map_frame: map            # Teach stores the dock's pose in this frame; the navigation goals are in it
base_frame: base_footprint  # the robot frame looked up in ~map_frame at Teach
move_base_action: move_base # the navigation stack's move_base_msgs/MoveBaseAction server
view_check_time: 2.0      # [s] (> 0.0) a goal asking for navigation looks this long for the dock in view (a
                          # trusted Target) before it navigates; in view, it docks from where it stands
view_map_tolerance: 0.5   # [m] (> 0.0) with the robot on the map: a trusted Target counts as the dock in view only
                          # with its goal this near the dock's map pose (a flat dock's reference fits other walls)
navigation_timeout: 180.0 # [s] (> 0.0) the navigation to the staging pose at most (FAILED_TO_STAGE)
# The charging / contact signal: '' docks as without one (docked = within tolerance). With one, docked
# means charging: the goal waits ~charge_timeout for it, else backs off and retries (FAILED_TO_CHARGE at the
# last), and Undock succeeds only once it says the charging ended.
charging_topic: ''        # e.g. battery_state (the simulator's), or the base's own topic
charging_type: battery_state  # (one of 'battery_state', 'bool') sensor_msgs/BatteryState (CHARGING or FULL) or std_msgs/Bool
charge_timeout: 5.0       # [s] (> 0.0) docked, the signal must say charging this soon; Undock waits this long for
                          # it to end
