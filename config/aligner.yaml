# aligner (rosrun laser_node aligner). Units: metres, radians, seconds; fitness in m^2.
# (In parentheses: the range; a value outside it refuses the node at start, naming it.)
lost_fitness: 0.0004      # [m^2] (> 0.0) PCL fitness (mean squared distance) above which the track is lost (2 cm RMS).
                          # Looser than the controller's fitness_threshold (0.0001, 1 cm RMS): range noise
                          # alone brings a true fit near 0.0001 at 1 m; such frames stop the robot (the
                          # controller's gate) but should not throw the track away
min_inlier_fraction: 0.6  # (>= 0.0 and <= 1.0) share of the reference that must lie within icp/fitness_max_range of the live cloud:
                          # a true fit sees most of it (from the starts nearly all, turned far at the goal
                          # still three quarters), a straight wall matching one board only about half.
                          # (One scanner alone is caught by require_both_scanners, not here.)
max_linear_speed: 0.3     # [m/s] (> 0.0) apparent goal motion faster than this (plus the margin) is a jump, not trusted
max_angular_speed: 1.5    # [rad/s] (> 0.0)
jump_margin_linear: 0.03  # [m] (>= 0.0)
jump_margin_angular: 0.05 # [rad] (>= 0.0)
require_both_scanners: true  # a cloud from one scanner only (its 'scanner' field) is tracked but not
                             # trusted: the reference is both scanners', and a dead scanner is a fault
min_scanners: 2           # (>= 1) with require_both_scanners: a trusted cloud holds this many scanners; 2 for
                          # laser_left and laser_right (config/aligner_industrial.yaml: all 4 of the list)
reacquire_after: 5        # (>= 1) untrusted frames in a row before the hypotheses are searched again
# Acquisition grid: goal poses in the robot frame tried on the first frame and when lost.
# It covers the thesis' starts: the dock in view, up to ~1.2 m and 30 deg from the goal.
# The ICP's point-to-point coarse stages pull in ~0.5 m / 30 deg from one start, so a coarse grid
# suffices: 27 alignments, in a thread beside the 10 Hz tracking.
hypothesis_x: [0.0, 0.6, 1.2]
hypothesis_y: [-0.6, 0.0, 0.6]
hypothesis_yaw: [-0.5, 0.0, 0.5]  # (numbers, each >= -pi and <= pi)
refine_best: 5            # (>= 1) best-fitting hypotheses refined, the one seeing most of the reference wins
icp:
  metric: point_to_line  # (one of 'point_to_point', 'point_to_line')
  max_iterations: 50  # (>= 1)
  transformation_epsilon: 1.0e-8  # (>= 0.0)
  euclidean_fitness_epsilon: 1.0e-10  # (>= 0.0)
  max_correspondence_distance: 0.1  # [m] (> 0.0) final stage
  coarse_distances: [1.0, 0.5]     # [m] (numbers, each > 0.0) point-to-point stages before it (acquisition only: tracking is
                                    # warm-started and runs the final stage alone). Not 2 m: a wall 1.5 m
                                    # away then pulls the reference off the dock from the starts along the
                                    # right board
  coarse_max_iterations: 10  # (>= 1)
  voxel_size: 0.01        # [m] (>= 0.0) VoxelGrid leaf on the live cloud: fewer points to match, no loss of
                          # accuracy (the scanner's noise is coarser; bench/results_icp.md runs with it)
  normal_radius: 0.04     # [m] (> 0.0) neighbourhood of the 2D line fits
  fitness_max_range: 0.03 # [m] (> 0.0) PCL's getFitnessScore(max_range): reference points without a live
                          # point this close are not seen (hidden), and do not count in the fitness
# Run after icp from its result: point-to-point, short correspondences. Line normals are biased
# where the dock bends (corner, battens) and the corner's bisector is the docking axis, so
# point-to-line alone ends 1-2 mm short along it; point-to-point from so close is unbiased.
icp_refine:
  enabled: true
  metric: point_to_point  # (one of 'point_to_point', 'point_to_line')
  max_iterations: 30  # (>= 1)
  transformation_epsilon: 1.0e-10  # (>= 0.0)
  euclidean_fitness_epsilon: 1.0e-12  # (>= 0.0)
  max_correspondence_distance: 0.03  # [m] (> 0.0)
  coarse_distances: []  # (numbers, each > 0.0)
  voxel_size: 0.0   # [m] (>= 0.0) none: the beams themselves. A VoxelGrid's cells are fixed in the cloud's
                    # own frame: along a flat face the live cloud's centroids fall where the reference's
                    # fell in the robot's frame wherever the robot stands along the face, and point-to-point
                    # pairs them at no offset. Where the position across comes from a few edges (a flat
                    # face's notch: bay_3 of the floor world) that held the estimate across at ~40 % of
                    # the true offset from the goal (up to 3.6 mm off); without it within 0-20 %
  normal_radius: 0.04  # (> 0.0)
  fitness_max_range: 0.03  # [m] (> 0.0) as above: this stage's fitness is the one published
# Health on /diagnostics (laser_node.health): the fit of the last frame and the latency.
diagnostic_period: 1.0    # [s] (> 0.0) how often /diagnostics is published (diagnostic_updater reads it too)
rate_window: 2.0          # [s] (> 0.0) latencies are measured over this much of the recent past
fitness_warn: 0.0001      # [m^2] (> 0.0) a trusted fit above this is WARN: the controller's fitness_threshold,
                          # above which the robot does not move (keep the two equal)
latency_warn: 0.2         # [s] (> 0.0 and < ~latency_error) cloud stamp to Target publication above this is WARN
latency_error: 0.35       # [s] (> 0.0) above this ERROR: the controller's stale_timeout, every Target too old
cloud_timeout: 1.0        # [s] (> 0.0) no combined cloud this long is ERROR (scan_combiner or the scanners down)
