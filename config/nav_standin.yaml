# laser_node nav_standin: the navigation stack's stand-in in the simulator (a move_base action
# server; not part of the package's runtime). Every tunable with its default (private parameters
# of the `nav_standin` node; simulator.launch nav_standin:=true loads this file). The table is
# laser_node.sim.navigation.NAV_STANDIN; test/test_nav_standin.py fails when they disagree.
# (In parentheses: the range; a value outside it refuses the node at start, naming it.)

world_file: thesis_dock.yaml   # the world the simulator runs: its walls are the map (boxes put down
                               # later are not); relative paths are looked up in config/worlds/
map_frame: map                 # frame of goals and map (the simulator's ~map_frame)
base_frame: base_footprint

# planning on a grid: a cell nearer a wall than robot_radius + min_clearance is blocked, and costs
# more the nearer it is to robot_radius + clearance
robot_radius: 0.178            # [m] (> 0.0 and <= 5.0) the disc kept clear (rectangle: half its diagonal)
clearance: 0.15                # [m] (>= 0.0 and <= 5.0) margin the paths keep where they can
min_clearance: 0.02            # [m] (>= 0.0 and <= 5.0 and < clearance) nearer: a goal inside an obstacle
grid_resolution: 0.05          # [m] (>= 0.005 and <= 1.0)

# following: turn in place to the next corner, drive to it, at the goal turn to its heading
max_linear_velocity: 0.4       # [m/s] (> 0.0 and <= 5.0)
max_angular_velocity: 1.0      # [rad/s] (> 0.0 and <= 10.0)
deceleration: 0.4              # [m/s^2] (> 0.0 and <= 10.0) speed ramped down to stop at each corner
min_linear_velocity: 0.03      # [m/s] (> 0.0 and <= 1.0) slowest drive command, above the wheel dead band
min_angular_velocity: 0.08     # [rad/s] (> 0.0 and <= 1.0) slowest turn command
xy_goal_tolerance: 0.03        # [m] (>= 0.001 and <= 1.0) reached: base_footprint this near the goal
yaw_goal_tolerance: 0.035      # [rad] (>= 0.001 and <= pi) and its heading this near (2 deg)
control_rate: 20.0             # [Hz] (>= 1.0 and <= 200.0) commands while a goal runs; none while idle
arrival_error_max: [0.0, 0.0, 0.0]  # [m, m, rad] (3 numbers, each >= 0.0 and <= 1.0) each goal is driven
                               # to with an offset drawn up to this (uniform, in the goal frame: along,
                               # across, heading), as a navigation stack arrives anywhere within its
                               # tolerance; zeros: exactly
seed: -1                       # (-1, or >= 0) random seed of those offsets; -1 draws one
max_goal_time: 180.0           # [s] (>= 1.0 and <= 3600.0) not reached by then: aborted
refuse_goals: false            # true: abort every goal at once, without motion (navigation failing)
