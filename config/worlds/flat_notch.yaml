# flat_notch: laser_node simulator world (format: src/laser_node/sim/world.py).
# Frame `world`: metres, radians. Built for the calibration benchmark (bench/bench_calibration_matrix.py).
name: flat_notch
description: >
  A flat 2 m dock face square to the robot with one notch (10 cm wide, 4 cm deep,
  off-centre), a box within 1.5 m, open sides. Along the face only the notch's two
  edges fix the translation: the calibration must know that this direction is weak.

# The robot centre 0.45 m in front of the face, facing it.
goal: [-0.45, 0.0, 0.0]
initial_pose: [-1.5, 0.2, 0.2]

groups:
  - name: dock
    pose: [0.0, 0.0, 0.0]
    polylines:
      - name: face_with_notch
        points: [[0.0, -1.0], [0.0, 0.10], [0.04, 0.10], [0.04, 0.20], [0.0, 0.20], [0.0, 1.0]]
  - name: clutter
    segments:
      - [2.5, -3.0, 2.5, 3.0]   # the one far wall behind the dock; the sides are open (no return)
    boxes:
      - {name: box, center: [-0.35, 1.45], size: [0.4, 0.3], yaw: 0.3}   # 1.45 m left of the robot
