# laser_node simulator: every tunable with its default (private parameters of
# the `simulator` node; launch/simulator.launch loads this file). The table is
# laser_node.sim.config.SIMULATOR; test/test_simulator.py fails when this file
# and its defaults disagree. Units: metres, radians, seconds (REP 103).
# (In parentheses: the range; a value outside it refuses the node at start, naming it.)

# ---------------------------------------------------------------- world, body
world_file: thesis_dock.yaml   # world YAML; relative paths are looked up in config/worlds/
initial_pose: []               # [x m, y m, yaw rad] (0 or 3 numbers) in world; [] = the world file's initial_pose
robot_radius: 0.178            # [m] (> 0.0 and <= 5.0) TurtleBot 2 body disc
self_occlusion: true           # beams crossing the body return where they leave it (the robot's
                               # own posts); consumers drop them by radius
footprint: []                  # [length m, width m] (0 or 2 numbers, each > 0.0 and <= 50.0) a rectangular body
                               # centred on base_footprint, length along x (the industrial robot: [2.0, 1.0]);
                               # [] = the disc of robot_radius

# ---------------------------------------------------------------- base (Kobuki)
base_type: diff                # (one of 'diff', 'omni') diff (Kobuki) or omni (a mecanum base: four wheels,
                               # linear.y honoured; the y axis takes the lateral rows, x the linear ones)
wheel_separation: 0.23         # [m] (> 0.0 and <= 5.0) Kobuki wheel track (left to right wheel centres)
wheel_base: 0.23               # [m] (> 0.0 and <= 20.0) omni: front to rear axle; the mecanum wheels turn the
                               # base with the lever (wheel_base + wheel_separation) / 2
max_linear_velocity: 0.7       # [m/s] (> 0.0 and <= 10.0) Kobuki top speed
max_lateral_velocity: 0.7      # [m/s] (> 0.0 and <= 10.0) omni: top speed sideways (linear.y)
max_angular_velocity: 3.14     # [rad/s] (> 0.0 and <= 50.0) Kobuki top turn rate, 180 deg/s
max_linear_acceleration: 1.0   # [m/s^2] (> 0.0 and <= 100.0)
max_lateral_acceleration: 1.0  # [m/s^2] (> 0.0 and <= 100.0) omni: sideways
max_angular_acceleration: 3.5  # [rad/s^2] (> 0.0 and <= 1000.0) turtlebot's velocity smoother uses 3.5
command_timeout: 0.6           # [s] (> 0.0 and <= 60.0) kobuki_node stops the base when commands stop this long
actuation_latency: 0.04        # [s] (>= 0.0 and <= 1.0) command receipt to wheel response
wheel_dead_band: 0.005         # [m/s] (>= 0.0 and <= 1.0) a wheel commanded slower than this does not turn
                               # (static friction): a 1 mm correction needs a short burst,
                               # not a crawl. Pure rotation below 0.043 rad/s does nothing.
wheel_slip_sigma: 0.01         # [fraction] (>= 0.0 and <= 0.5) std. dev. of ground vs wheel speed per wheel
                               # (omni: each of the four);
                               # odometry integrates wheel speed, so it drifts ~1 %
wheel_slip_time_constant: 1.0  # [s] (> 0.0 and <= 1000.0) correlation time of that error (slip is not white noise)
physics_rate: 200.0            # [Hz] (> 0.0 and <= 10000.0) integration step; commands and timeouts split steps exactly

# ---------------------------------------------------------------- the robot as built, not as told
# A real robot is not the one its integrator describes: the scanners are mounted a few mm and
# about a degree from what a ruler gave (~left_to_base), the base turns about a point a few mm
# from base_footprint (caster, tyre wear), and each wheel's effective radius differs from the
# nominal by up to ~1 %. Each run draws these once from `seed` (the simulator logs them and sets
# ~true/... parameters); a given list fixes a value. `exact: true` is the ideal robot.
exact: false                   # true: mountings as told, turning about base_footprint, exact wheels
mounting_error_max: [0.005, 0.005, 0.01745]  # [m, m, rad] (3 numbers, each >= 0.0 and <= 0.5) per component, uniform (5 mm, 1 deg)
laser_left_mounting_error: []  # [dx m, dy m, dyaw rad] (0 or 3 numbers, each >= -0.5 and <= 0.5) true - told; [] draws it
laser_right_mounting_error: [] # [dx m, dy m, dyaw rad] (0 or 3 numbers, each >= -0.5 and <= 0.5); [] draws it
turning_centre_max: 0.005      # [m] (>= 0.0 and <= 0.5) per axis, uniform
turning_centre: []             # [x m, y m] (0 or 2 numbers, each >= -1.0 and <= 1.0) of the point the base turns
                               # about, in base_footprint; [] draws it
wheel_scale_error_max: 0.01    # [fraction] (>= 0.0 and < 0.5) ground speed / encoder speed - 1 per wheel, uniform
wheel_scale_errors: []         # (0 or 2 or 4 numbers, each > -0.5 and < 0.5) [left, right], or with omni
                               # [front_left, front_right, rear_left, rear_right]; [] draws them

# ---------------------------------------------------------------- odometry, truth, TF
odom_rate: 50.0                # [Hz] (> 0.0 and <= 1000.0) kobuki_node's rate
odom_frame: odom
base_frame: base_footprint
world_frame: world
publish_odom_tf: true          # odom -> base_footprint, as kobuki_node does
publish_world_tf: true         # world -> odom so that world -> base_footprint is the truth
                               # (rviz shows everything in world)
ground_truth_rate: 50.0        # [Hz] (> 0.0 and <= 1000.0) ground_truth/pose, the Vicon stand-in
ground_truth_sigma_xy: 0.0003  # [m] (>= 0.0 and <= 0.1) its position noise (sub-millimetre)
ground_truth_sigma_yaw: 0.0005 # [rad] (>= 0.0 and <= 0.1) its heading noise
map_frame: ''                  # a perfect localizer: map_frame -> odom on TF in place of world -> odom, and
                               # world -> map_frame the identity, so map_frame -> base_footprint is the
                               # ground truth (the navigation stand-in nav_standin needs `map`); '' = no map

# ---------------------------------------------------------------- charging contacts of the docks
# A world file may give a dock `contacts` (src/laser_node/sim/world.py): where base_footprint is
# when they just touch. They mate while the robot stands in this window (a dock's own `window`
# wins); sprung, they do not stop the body.
contacts_across: 0.004         # [m] (> 0.0 and <= 1.0) at most this far across the approach
contacts_yaw: 0.01745          # [rad] (> 0.0 and <= pi) heading at most this far off (1 deg)
contacts_press: [0.002, 0.005] # [m] (2 numbers, each >= 0.0 and <= 1.0) [min, max] pressed along the approach
battery_state_rate: 5.0        # [Hz] (> 0.0 and <= 1000.0) battery_state (sensor_msgs/BatteryState):
                               # CHARGING while mated, else DISCHARGING; a world without contacts
                               # publishes none

# ---------------------------------------------------------------- scanners of any model, any number
# [] is the TurtleBot: laser_left and laser_right, URG-04LX-UG01, with the rows below. Otherwise a list,
# one mapping per scanner (the industrial robot: config/simulator_industrial.yaml):
#   name: laser_front_left        topic <name>/scan, frame <name> unless `frame` is given
#   model: sick_s300.yaml         a scanner model in config/scanners/ (or a path): sick_s300.yaml,
#                                 hokuyo_ust10lx.yaml, urg04lx.yaml
#   pose: [x, y, yaw]             [m, m, rad] mounting in base_footprint as told (TF carries it)
#   phase: 0.013                  optional [s] (>= 0.0 and <= 10.0) first sweep; default drawn in [0, scan_time)
#   mounting_error: [dx, dy, dyaw] optional [m, m, rad] (each >= -0.5 and <= 0.5) true - told; default drawn
#                                 within mounting_error_max
scanners: []                   # (a list of {name, model, pose, frame?, phase?, mounting_error?})

# ---------------------------------------------------------------- scanners (URG-04LX-UG01)
laser_left_pose: [0.10, 0.10, 1.1781]    # [m, m, rad] (3 numbers) in base_footprint (interface.md)
laser_right_pose: [0.10, -0.10, -1.1781] # [m, m, rad] (3 numbers)
laser_left_frame: laser_left
laser_right_frame: laser_right
laser_left_phase: 0.0          # [s] (>= 0.0 and <= 10.0) start of the first sweep; the two scanners are not
laser_right_phase: 0.043       # [s] (>= 0.0 and <= 10.0) synchronised, as two free-running sensors are not
scan_time: 0.1                 # [s] (> 0.0 and <= 10.0) sweep period, 10 Hz
scan_jitter: 0.001             # [s] (>= 0.0) std. dev. of each period, below a fifth of scan_time: the phase wanders
# As hokuyo_node publishes an URG-04LX-UG01 (682 beams):
angle_min: -2.08621            # [rad] (>= -pi and <= pi and < ~angle_max)
angle_max: 2.09235             # [rad] (>= -pi and <= pi)
angle_increment: 0.00613592    # [rad] (>= 0.0001 and <= pi) 360 deg / 1024
time_increment: 9.765625e-05   # [s] (>= 0.0 and <= 1.0) 0.1 s / 1024; beam i is taken at stamp + i * this;
                               # a sweep must fit in scan_time
range_min: 0.02                # [m] (>= 0.0 and < ~range_max)
range_max: 5.6                 # [m] (> 0.0 and <= 1000.0)
range_resolution: 0.001        # [m] (> 0.0 and <= 1.0) ranges come in millimetres
# Range noise. Datasheet: +-30 mm up to 1 m, +-3 % of the range beyond.
# Read as 3 sigma (a tolerance nearly every reading meets; measured URG-04LX
# standard deviations are of this order): sigma 10 mm, then 1 % of the range.
# For the pessimistic reading (tolerance = 1 sigma) use 0.03 and 0.03.
range_noise: true              # false: exact ranges (still quantised to range_resolution)
noise_sigma_near: 0.01         # [m] (>= 0.0 and <= 1.0) std. dev. up to noise_near_limit
noise_fraction_far: 0.01       # [fraction] (>= 0.0 and <= 0.5) std. dev. / range beyond it
noise_near_limit: 1.0          # [m] (> 0.0 and <= 1000.0)
# No return within range_max: +inf as hokuyo_node 1.7.8 reports it, or with
# error_codes: true the raw SCIP codes below range_min that older hokuyo_node
# versions and urg_node publish (consumers must drop them: laser_node.scan does).
error_codes: false
error_code_values: [0.0, 0.007, 0.006, 0.015]         # [m] (numbers, each >= 0.0) each below range_min
error_code_weights: [12699.0, 436.0, 143.0, 62.0]     # (numbers, each >= 0.0) their counts in a real URG-04LX bag

# ---------------------------------------------------------------- time
publish_clock: false           # publish /clock and run on the simulator's own clock
                               # (every node needs /use_sim_time: simulator.launch sets it)
speed_factor: 1.0              # (> 0.0 and <= 1000.0) with publish_clock: simulated s per wall s while the
                               # machine keeps up (it slows down rather than skip); see bench/results_simulator.md
clock_rate: 100.0              # [Hz] (> 0.0 and <= 10000.0) /clock messages per simulated second (each costs every
                               # sim-time node a callback; 10 ms is finer than any node's period)
seed: -1                       # (-1, or >= 0) random seed; -1 draws one
synchronous_publish: true      # rospy publishers write in the loop, not via a send thread per
                               # subscriber: less CPU (bench/results_simulator.md); a subscriber
                               # that stops reading for seconds then stalls the simulator
