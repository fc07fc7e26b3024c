# Start families of the thesis' experiments (chapter 5), as ranges of the start pose in the
# goal's frame: x forward (towards the dock), y left, yaw relative to the goal heading.
# Units: metres, radians. Each trial draws uniformly within the ranges, seeded.
families:
  near:    # on the dock axis, 0.2-0.3 m behind the goal
    x: [-0.30, -0.20]
    y: [-0.02, 0.02]
    yaw: [-0.09, 0.09]
  far:     # on the dock axis, ~1 m behind the goal
    x: [-1.05, -0.95]
    y: [-0.05, 0.05]
    yaw: [-0.17, 0.17]
  left:    # ~1 m away, along the left board of the dock, turned towards the dock
    x: [-0.75, -0.65]
    y: [0.60, 0.70]
    yaw: [-0.52, -0.35]
  right:   # the mirror image, along the right board
    x: [-0.75, -0.65]
    y: [-0.70, -0.60]
    yaw: [0.35, 0.52]
trials: 10                # per family
seed: 2019                # of the start poses and of the simulated robot's errors (the same robot on --resume)
trial_timeout: 150.0      # [s] of ROS time; a trial not docked by then counts as failed
calibration_cycles: 6     # cycles of the unattended calibration at the goal (the first that agrees with
                          # its predecessor is saved: 2 at the earliest)
calibration_scans_per_cycle: 30  # scan pairs per cycle: a short calibration is plenty for docking
                          # (reference and live cloud share the transform); the calibration's own
                          # precision is checked in test/test_calibration_core.py and measured in
                          # bench/results_calibration.md. The default ~mode (docking) gates them as
                          # docking needs (bench/results_calibration_need.md)
