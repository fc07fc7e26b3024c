# laser_calibration (rosrun laser_node calibration). Units: metres, radians, seconds.
# (In parentheses: the range; a value outside it refuses the node at start, naming it.)
# After every cycle the node logs one progress line (cycle, the 1-sigma against the target, the time left from
# the 1/sqrt(time) outlook, mode) and publishes it on ~progress (laser_node/CalibrationProgress).
cycles: 0                 # (0, or >= 2) exit after this many cycles, saving every accepted one. 1 is refused:
                          # a cycle is accepted only when it agrees with the one before it.
                          # 0 = the default length: average until an accepted cycle's 1-sigma is at the target
                          # (~mode's, or target_sigma_xy / target_sigma_yaw below), save that one and exit; refuse (exit 1,
                          # nothing written) after max_cycles, or as soon as the 1-sigma, falling as
                          # 1/sqrt(time), cannot reach the target within 1.5 x max_cycles, or when target_patience
                          # cycles at the target were all refused. (With save_transform false: until shutdown.)
max_cycles: 120           # (>= 2) the default length's limit: 120 cycles of 100 pairs = 20 min still. To the
                          # target (~mode below) the thesis' dock needs 2 cycles (20 s) in docking mode; in survey
                          # mode ~80 cycles (13 min), an 80 deg dock ~100 (17 min)
scans_per_cycle: 100      # (>= 1) scan pairs per cycle (10 s at 10 Hz). All scans since the robot last moved
                          # are averaged beam by beam: range noise falls with sqrt(n), nothing blurs.
                          # With URG-04LX noise (10 mm) and the thesis' mounting at the thesis' dock the
                          # yaw scatters by ~1 deg / sqrt(scans) (1 sigma): 10 cycles (100 s) ~0.03 deg,
                          # 80 cycles ~0.011 deg (bench/results_calibration.md)
save_transform: true      # false: keep transform.txt, take only a new reference (a new goal)
left_to_base: [0.10, 0.10, 1.1781]   # [m, m, rad] measured mounting of laser_left in base_footprint
use_tf: false             # true: left_to_base is read once at start from TF (base_footprint -> laser_left), where the
                          # robot's URDF (robot_state_publisher) publishes the scanners' mountings
tf_timeout: 5.0           # [s] (> 0.0) use_tf: how long to wait for that transform before refusing to start
publish_tf: false         # true: a saved calibration is published on /tf_static (base_footprint -> laser_right, and
                          # base_footprint -> laser_left unless use_tf) so rviz shows the calibrated mounting. Off by
                          # default: a URDF that has these joints publishes them already, and two publishers of one
                          # frame make TF flip between them. Either way a saved calibration writes the mounting as a
                          # URDF joint and a static_transform_publisher line beside transform_file.
initial_yaw: 3.92699      # [rad] ICP initial guess of the right -> left rotation (225 deg, thesis)
initial_translation: []   # [m] (0 or 2 numbers) [x, y] of the guess in laser_left; [] = the right scanner mounted as the
                          # mirror image of the left one (with the thesis' mounting, exactly 225 deg)
reference_radius: 0.8     # [m] (> 0.0) the reference keeps points closer than this to the robot centre
self_filter_radius: 0.2   # [m] (>= 0.0 and < ~reference_radius and < ~calibration_radius) closer points are the robot's own body (TurtleBot 2 radius 0.178 m)
calibration_radius: 1.5   # [m] (> 0.0) only points this close take part in the alignment (the dock, not the room)
max_rms: 0.01             # [m] (> 0.0) refuse a cycle whose RMS over the overlapping points is above this
min_overlap_points: 60    # (>= 1) refuse when fewer right points have a left point within overlap_distance
overlap_distance: 0.01    # [m] (> 0.0)
min_dock_points: 100      # (>= 1) refuse when a scanner sees fewer points within reference_radius
free_space_margin: 0.05   # [m] (>= 0.0) a point this far in front of where the other scanner's beam ended lies in free space
max_free_space_violations: 0.02  # (>= 0.0 and <= 1.0) share of such points above which the alignment is wrong (refused)
max_cycle_change_xy: 0.003    # [m] (> 0.0) a cycle is accepted when it agrees with the previous one this well
max_cycle_change_yaw: 0.007   # [rad] (> 0.0) (0.4 deg): the scanners overlap only near the dock's corner, and
                              # with short cycles results scatter by a few tenths of a degree there
initial_yaw_hypotheses: [0.0, -0.35, 0.35, -0.7, 0.7]  # [rad] (numbers, each >= -pi and <= pi) tried around initial_yaw on the first cycle
scene_change: 0.003       # [m] (> 0.0) a beam whose mean moved by more than this and 3 sigma of its scatter has moved
scene_change_share: 0.1   # (> 0.0 and <= 1.0) when more than this share of the beams seen before has moved, the robot moved: the
                          # average restarts (~poses > 1: a new pose). A 1 deg turn moves a quarter to a third.
max_translation_offset: 0.1  # [m] (> 0.0) refuse a result that puts laser_right farther than this from where the
                          # guess puts it: positions are measured with a ruler, and the dock turned by 90 deg
                          # about its corner fits itself, respects free space, but moves the scanner ~0.5 m
# The line model of the fine stage: each averaged scan cut into straight pieces (split where neighbouring
# points are farther apart than line_max_gap or the chain bends more than line_tolerance), each piece
# fitted whole. Points on no piece of at least line_min_points points constrain nothing.
line_max_gap: 0.03        # [m] (> 0.0)
line_tolerance: 0.006     # [m] (> 0.0) several times the averaged scans' noise, well under a batten's 35 mm
line_min_points: 8        # (>= 2)
# The fine stage (laser_node.calibration.fit): right points onto the left line model and left
# points onto the right one, every pose, in one Gauss-Newton fit; pairs beyond 3 robust sigma are trimmed.
fine_correspondence_distances: [0.04, 0.02, 0.01]  # [m] (numbers, each > 0.0) three windows, widest first: the coarse result can
                          # be 1-2 cm off at a corner that is not square; a 1 cm window alone has wrong minima ~8 mm apart
fine_max_iterations: 30   # (>= 1) Gauss-Newton steps per window at most (each finds the pairs again)
# How precise: ~mode names a set of 1-sigma targets and limits (laser_node.calibration.params.MODES, the why there):
#   docking (the default): what docking needs. The reference and the live cloud are built with the one transform,
#     so its error cancels at the goal: told 10 mm or 2 deg wrong (5 mm and 1 deg together), the robot still
#     docks within the accuracy, at 5 deg not from 1 m (bench/results_calibration_need.md). Targets 0.5 mm / 0.1 deg (that error at 10 sigma, 4 sigma = 2 mm /
#     0.4 deg), limits 1.5 mm / 0.33 deg (3 sigma at it): at the thesis' dock 2 cycles (20 s of scanning).
#   survey: a mounting kept for good (the URDF, other sensors), every saved transform within 2 mm / 0.05 deg and
#     ten in a row agreeing within 1 mm / 0.05 deg: targets 0.2 mm / 0.0115 deg (the spread of ten draws is
#     < 4.5 sigma 95 % of the time: 0.05 deg is 4.4 sigma), limits 1 mm / 0.0333 deg (3 sigma at the
#     never-exceed 3 mm / 0.1 deg): ~60-100 cycles (10-17 min) at the thesis' dock.
# The yaw's 1-sigma falls as 1/sqrt(time): ~0.1 deg after 100 scan pairs at one pose of the thesis' dock.
mode: docking             # (one of 'docking', 'survey')
# Each of these four at 0 is the mode's; another value takes its place.
max_sigma_xy: 0.0         # [m] (0.0, or > 0.0) refuse any cycle whose 1-sigma along the least constrained
                          # translation is above this (a fixed ~cycles saves every cycle within the limits)
max_sigma_yaw: 0.0        # [rad] (0.0, or > 0.0) refuse any cycle whose yaw 1-sigma is above this
# The default length (cycles 0) averages on until the 1-sigma is at these targets (never above the limits).
target_sigma_xy: 0.0      # [m] (0.0, or > 0.0) along the least constrained translation
target_sigma_yaw: 0.0     # [rad] (0.0, or > 0.0)
target_patience: 3        # (>= 1) cycles at the target 1-sigma refused all the same (ambiguous, free space...)
                          # that end the default length: averaging longer does not change the scene's geometry
# The covariance counts each point's noise as independent; what does not average away is counted too:
# the residuals' correlation along each line over this many neighbouring beams (Newey-West weights) scales each
# scanner's variance (a range error that follows the surface: colour, incidence, a bent board), and the pairs'
# residuals across the two scanners, when larger than that noise predicts, scale the whole covariance by the
# ratio (the fit's reduced chi-square; never below 1). 8 beams = 2.5 cm along a board at 0.5 m.
noise_correlation_lags: 8 # [beams] (>= 0) 0: independent noise
# Ambiguity: the winner is refined again from starts this far off; another minimum (farther than
# ambiguity_distance and 3 sigma) whose cost is within ambiguity_cost_ratio of the winner's: refused.
ambiguity_offset_xy: 0.015   # [m] (>= 0.0)
ambiguity_offset_yaw: 0.01   # [rad] (>= 0.0) (0.57 deg)
ambiguity_cost_ratio: 1.25   # (>= 1.0) truncated cost (sum of min(r^2, window^2) over all points) ratio
ambiguity_distance: 0.001    # [m] (> 0.0) (yaw: this over a 0.3 m lever arm)
# More poses: with poses > 1, turn the robot in place a few degrees between static batches (on command or
# by hand); each batch is averaged alone and one transform is fitted to all. The reference is the first pose's.
poses: 1                  # (>= 1) static poses fitted together (1: the thesis' single pose)
min_pose_scans: 50        # (>= 1) a pose averaged over fewer scans than this is dropped when the robot moves on
report_file: ''           # '' = calibration_report.yaml next to transform_file (the node's default; with scanners
                          # mountings_report.yaml next to mountings_file)
# N scanners calibrated together (laser_node.calibration.joint; config/calibration_industrial.yaml for the four-corner
# robot): each {name, pose: [x m, y m, yaw rad] measured in base_footprint, topic (default <name>/scan), frame
# (default the name)}; the first is the gauge, held at its pose. [] = the two-scanner calibration (transform.txt).
scanners: []              # (a list of {name, pose, topic?, frame?})
mountings_file: ~/.ros/laser_node/mountings.yaml  # with scanners: each mounting and its covariance (accepted only)
pair_slop: 0.06           # [s] (> 0.0) scans of the two scanners further apart are not paired
scan_timeout: 5.0         # [s] (> 0.0) a scanner silent this long is reported by topic name (and the run fails)
# The coarse stage: point-to-line with long correspondences pulls in a start tens of degrees off; it runs
# from every initial guess on every cycle. Its local normals bend at corners: its result is only a start.
icp_coarse:
  metric: point_to_line  # (one of 'point_to_point', 'point_to_line')
  max_iterations: 100  # (>= 1)
  transformation_epsilon: 1.0e-10     # (>= 0.0) PCL: converged when the squared translation step is below [m^2]
  euclidean_fitness_epsilon: 1.0e-12  # (>= 0.0) PCL: relative change of the mean squared error
  max_correspondence_distance: 0.05   # [m] (> 0.0) final stage
  coarse_distances: [0.2, 0.1]        # [m] (numbers, each > 0.0) stages run before it
  voxel_size: 0.0                     # [m] (>= 0.0) no voxel filter: every point counts
  normal_radius: 0.02                 # [m] (> 0.0) short: the overlap is near the dock's corner and battens
