# The thesis' dock in a room: laser_node simulator world (see
# src/laser_node/sim/world.py for the format). Frame `world`: metres,
# radians, x along the room's long side, z up. Poses are [x, y, yaw].
name: thesis_dock
description: >
  Two 1 m x 1 m wooden boards joined at a right angle, the robot docks facing
  into the inner corner; vertical battens on the inner faces at irregular
  spacing make the ICP alignment unambiguous (a bare right angle lets ICP
  slide along either board). Room 6 m x 5 m, dock off-centre.

# Where the robot stands at calibration: centre 0.47 m from the inner corner
# (about 0.15 m clearance between the body and each board), facing it.
goal: [4.73, 2.1, 0.0]
# Where it is put down by default: ~1.5 m back, off to the side, turned.
initial_pose: [3.3, 1.7, 0.25]

groups:
  - name: room
    # Not symmetric about the dock: the dock is 0.8 m from the far wall,
    # 2.1 m from the right-hand one, and the cabinet and pillar break the rest.
    polylines:
      - {name: walls, points: [[0.0, 0.0], [6.0, 0.0], [6.0, 5.0], [0.0, 5.0]], closed: true}
    boxes:
      - {name: cabinet, center: [1.0, 4.7], size: [1.2, 0.6]}
      - {name: pillar, center: [2.4, 0.65], size: [0.3, 0.3]}

  - name: dock
    # Origin at the inner corner; local x points from the robot into the corner.
    pose: [5.2, 2.1, 0.0]
    groups:
      - name: left_board
        # x runs along the inner face from the corner (135 deg), local +y points
        # into the dock, so the board lies at y < 0 and battens at y > 0.
        pose: [0.0, 0.0, 2.35619449]
        boxes:
          - {name: board, center: [0.5, -0.009], size: [1.0, 0.018]}   # 18 mm plywood
          # battens 45 mm wide, 35 mm deep; centres 0.22, 0.51, 0.83 m from the corner
          - {name: batten_1, center: [0.22, 0.0175], size: [0.045, 0.035]}
          - {name: batten_2, center: [0.51, 0.0175], size: [0.045, 0.035]}
          - {name: batten_3, center: [0.83, 0.0175], size: [0.045, 0.035]}
      - name: right_board
        # -135 deg: local -y points into the dock, the mirror image of the left.
        pose: [0.0, 0.0, -2.35619449]
        boxes:
          - {name: board, center: [0.5, 0.009], size: [1.0, 0.018]}
          # only two battens, at 0.30 and 0.68 m: no left/right symmetry either
          - {name: batten_1, center: [0.30, -0.0175], size: [0.045, 0.035]}
          - {name: batten_2, center: [0.68, -0.0175], size: [0.045, 0.035]}
