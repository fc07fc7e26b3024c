# dock_120deg: laser_node simulator world (format: src/laser_node/sim/world.py).
# Frame `world`: metres, radians. Built for the calibration benchmark (bench/bench_calibration_matrix.py).
name: dock_120deg
description: >
  Two 1 m boards meeting at 120 deg (a shallow dock), three 3 cm battens on each,
  a box within 1.5 m, open sides.

# The robot centre 0.45 m in front of the inner corner, on the dock's axis, facing it.
goal: [-0.45, 0.0, 0.0]
initial_pose: [-1.5, 0.2, 0.2]

groups:
  - name: dock
    # Origin at the inner corner; local x points from the robot into the corner.
    pose: [0.0, 0.0, 0.0]
    groups:
      - name: left_board
        # x along the inner face from the corner (120 deg); the battens face the robot.
        pose: [0.0, 0.0, 2.09439510]
        boxes:
          - {name: board, center: [0.5, -0.009], size: [1.0, 0.018]}   # 18 mm plywood
          - {name: batten_1, center: [0.250, 0.0150], size: [0.030, 0.030]}
          - {name: batten_2, center: [0.500, 0.0150], size: [0.030, 0.030]}
          - {name: batten_3, center: [0.800, 0.0150], size: [0.030, 0.030]}
      - name: right_board
        # x along the inner face from the corner (-120 deg); the battens face the robot.
        pose: [0.0, 0.0, -2.09439510]
        boxes:
          - {name: board, center: [0.5, 0.009], size: [1.0, 0.018]}   # 18 mm plywood
          - {name: batten_1, center: [0.200, -0.0150], size: [0.030, 0.030]}
          - {name: batten_2, center: [0.450, -0.0150], size: [0.030, 0.030]}
          - {name: batten_3, center: [0.650, -0.0150], size: [0.030, 0.030]}
  - name: clutter
    # Inside the calibration radius (1.5 m) or at its edge: seen by one scanner, or by both from different sides.
    segments:
      - [2.5, -3.0, 2.5, 3.0]   # the one far wall behind the dock; the sides are open (no return)
    boxes:
      - {name: box, center: [-0.35, 1.45], size: [0.4, 0.3], yaw: 0.3}   # 1.45 m left of the robot
