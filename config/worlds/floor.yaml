# floor: laser_node simulator world (format: src/laser_node/sim/world.py). Frame `world`: metres, radians.
# A floor as robots are deployed on: several docks, each with charging contacts, reached by
# navigation (nav_standin) between them. With ~map_frame map the simulator's world is the map.
name: floor
description: >
  A 16 m x 8 m hall with a 2 m wide corridor along its north side (open to the hall at the west
  end, x < 3 m), two pillars and a shelf. Four docks of two shapes: bay_1 and bay_2 are the thesis'
  right-angle dock (two 1 m boards, battens at irregular spacing, each bay its own pattern); bay_3
  is a flat station (a 1 m block with one notch) on the corridor's north wall, 1 m beside a
  look-alike block of the same size whose notch sits mirrored; bay_4 is a flat station like bay_3 on the hall's west
  wall whose contacts mate only within +-0.03 mm and +-0.005 deg (far narrower than any docking
  tolerance: the dock where charging fails).

# Goals (base_footprint at the middle of each dock's press window, where Teach records the dock):
#   bay_1 [14.73, 3.0, 0.0]    bay_2 [8.0, 1.27, -1.57079633]
#   bay_3 [10.0, 9.45, 1.57079633]    bay_4 [0.55, 5.0, 3.14159265]
goal: [14.73, 3.0, 0.0]
# Out of view of every dock (the URG-04LX sees 5.6 m): 10.7 m from bay_1, 4.9 m from bay_2.
initial_pose: [4.0, 5.0, 0.0]

groups:
  - name: hall
    polylines:
      - {name: walls, points: [[0.0, 0.0], [16.0, 0.0], [16.0, 10.0], [0.0, 10.0]], closed: true}
    segments:
      - [3.0, 8.0, 16.0, 8.0]    # the corridor's south wall; the corridor is y 8 to 10
    boxes:
      - {name: pillar_west, center: [6.0, 3.0], size: [0.3, 0.3]}
      - {name: pillar_east, center: [11.0, 5.5], size: [0.3, 0.3]}
      - {name: shelf, center: [13.5, 6.8], size: [2.0, 0.5]}

  - name: bay_1
    # The thesis' dock against the east wall. Origin at the inner corner; local x points from the
    # robot into the corner.
    pose: [15.2, 3.0, 0.0]
    # base_footprint 0.47 m from the corner when the contacts are pressed 3.5 mm (mid-window)
    contacts: {pose: [-0.4735, 0.0, 0.0]}
    groups:
      - name: left_board
        pose: [0.0, 0.0, 2.35619449]
        boxes:
          - {name: board, center: [0.5, -0.009], size: [1.0, 0.018]}
          - {name: batten_1, center: [0.22, 0.0175], size: [0.045, 0.035]}
          - {name: batten_2, center: [0.51, 0.0175], size: [0.045, 0.035]}
          - {name: batten_3, center: [0.83, 0.0175], size: [0.045, 0.035]}
      - name: right_board
        pose: [0.0, 0.0, -2.35619449]
        boxes:
          - {name: board, center: [0.5, 0.009], size: [1.0, 0.018]}
          - {name: batten_1, center: [0.30, -0.0175], size: [0.045, 0.035]}
          - {name: batten_2, center: [0.68, -0.0175], size: [0.045, 0.035]}

  - name: bay_2
    # The same shape against the south wall, facing south, with its own batten pattern.
    pose: [8.0, 0.8, -1.57079633]
    contacts: {pose: [-0.4735, 0.0, 0.0]}
    groups:
      - name: left_board
        pose: [0.0, 0.0, 2.35619449]
        boxes:
          - {name: board, center: [0.5, -0.009], size: [1.0, 0.018]}
          - {name: batten_1, center: [0.26, 0.0175], size: [0.045, 0.035]}
          - {name: batten_2, center: [0.61, 0.0175], size: [0.045, 0.035]}
          - {name: batten_3, center: [0.88, 0.0175], size: [0.045, 0.035]}
      - name: right_board
        pose: [0.0, 0.0, -2.35619449]
        boxes:
          - {name: board, center: [0.5, 0.009], size: [1.0, 0.018]}
          - {name: batten_1, center: [0.35, -0.0175], size: [0.045, 0.035]}
          - {name: batten_2, center: [0.72, -0.0175], size: [0.045, 0.035]}

  - name: bay_3
    # A flat station on the corridor's north wall: a 1.0 m block standing 0.1 m proud of the wall
    # (its ends within the reference radius fix the position along the face), one notch 0.12 m
    # wide and 0.04 m deep off-centre. Origin on the face's centre; local x points
    # into the station (north), local y to the robot's left (west).
    pose: [10.0, 9.9, 1.57079633]
    # base_footprint 0.45 m from the face when the contacts are pressed 3.5 mm
    contacts: {pose: [-0.4535, 0.0, 0.0]}
    polylines:
      - name: face_with_notch
        points: [[0.1, -0.5], [0.0, -0.5], [0.0, 0.08], [0.04, 0.08], [0.04, 0.20], [0.0, 0.20], [0.0, 0.5],
                 [0.1, 0.5]]

  - name: lookalike
    # Not a dock: 1 m east of bay_3 a block of the same size and depth, its notch mirrored.
    pose: [12.0, 9.9, 1.57079633]
    polylines:
      - name: face_with_notch
        points: [[0.1, -0.5], [0.0, -0.5], [0.0, -0.20], [0.04, -0.20], [0.04, -0.08], [0.0, -0.08], [0.0, 0.5],
                 [0.1, 0.5]]

  - name: bay_4
    # bay_3's shape on the hall's west wall, facing east; contacts too narrow to mate by docking.
    pose: [0.1, 5.0, 3.14159265]
    contacts:
      pose: [-0.4535, 0.0, 0.0]
      # A docking within its 1 mm / 0.17 deg tolerances lands in this window by chance well under 1 % of the time.
      window: {across: 0.00003, yaw: 0.00009, press: [0.0033, 0.0037]}
    polylines:
      - name: face_with_notch
        points: [[0.1, -0.5], [0.0, -0.5], [0.0, 0.08], [0.04, 0.08], [0.04, 0.20], [0.0, 0.20], [0.0, 0.5],
                 [0.1, 0.5]]
