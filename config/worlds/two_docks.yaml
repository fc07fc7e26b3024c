# Two docks in the thesis' room: the thesis' dock (east) and a second one against the west wall,
# with its own batten pattern (laser_node simulator world; src/laser_node/sim/world.py for the format).
# For the named-docks tests: each is taught at its own goal and docked onto by name.
name: two_docks
description: >
  The thesis' room and dock, plus a second right-angle dock of the same boards facing west.

# The east (thesis') dock's goal; the west dock's is [1.27, 2.6, 3.14159265].
goal: [4.73, 2.1, 0.0]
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
  - name: dock_west
    # Origin at the inner corner; local x points from the robot into the corner.
    # facing the other way, against the west wall; its own batten pattern
    pose: [0.8, 2.6, 3.14159265]
    groups:
      - name: left_board
        # x runs along the inner face from the corner (135 deg), local +y points
        # into the dock, so the board lies at y < 0 and battens at y > 0.
        pose: [0.0, 0.0, 2.35619449]
        boxes:
          - {name: board, center: [0.5, -0.009], size: [1.0, 0.018]}   # 18 mm plywood
          # battens 45 mm wide, 35 mm deep; centres 0.26, 0.61, 0.88 m from the corner
          - {name: batten_1, center: [0.26, 0.0175], size: [0.045, 0.035]}
          - {name: batten_2, center: [0.61, 0.0175], size: [0.045, 0.035]}
          - {name: batten_3, center: [0.88, 0.0175], size: [0.045, 0.035]}
      - name: right_board
        # -135 deg: local -y points into the dock, the mirror image of the left.
        pose: [0.0, 0.0, -2.35619449]
        boxes:
          - {name: board, center: [0.5, 0.009], size: [1.0, 0.018]}
          # only two battens, at 0.30 and 0.68 m: no left/right symmetry either
          - {name: batten_1, center: [0.30, -0.0175], size: [0.045, 0.035]}
          - {name: batten_2, center: [0.68, -0.0175], size: [0.045, 0.035]}
