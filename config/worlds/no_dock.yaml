# The thesis_dock room without the dock (see thesis_dock.yaml): a robot
# put down here must find nothing to dock to and stay where it is.
name: no_dock
description: Room 6 m x 5 m with a cabinet and a pillar, no dock.

# The same poses as thesis_dock.yaml, so that a test can swap the world only.
goal: [4.73, 2.1, 0.0]
initial_pose: [3.3, 1.7, 0.25]

groups:
  - name: room
    polylines:
      - {name: walls, points: [[0.0, 0.0], [6.0, 0.0], [6.0, 5.0], [0.0, 5.0]], closed: true}
    boxes:
      - {name: cabinet, center: [1.0, 4.7], size: [1.2, 0.6]}
      - {name: pillar, center: [2.4, 0.65], size: [0.3, 0.3]}
