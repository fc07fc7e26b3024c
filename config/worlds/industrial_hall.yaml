# industrial_hall: laser_node simulator world (format: src/laser_node/sim/world.py).
# Frame `world`: metres, radians. For the industrial robot (config/simulator_industrial.yaml:
# a 2.0 x 1.0 m mecanum base, four S300-class scanners at its corners).
name: industrial_hall
description: >
  A 30 m x 20 m hall with a grid of pillars and three rows of pallet racks. On the east wall a
  charging station: a 2.4 m wide block whose flat face has one notch (0.30 m wide, 0.08 m deep,
  off-centre) and a bollard on each side. The robot docks backing onto it, so the station is
  seen by the rear scanners (laser_rear_left, laser_rear_right) from behind; along the face only
  the notch's edges and the bollards fix the position.

# The robot centre 1.25 m in front of the face (its rear 0.25 m from it), facing away (yaw pi).
goal: [27.55, 10.0, 3.14159265]
# Put down ~3 m from the goal, off to the side, turned.
initial_pose: [24.6, 9.0, 2.8]

groups:
  - name: hall
    polylines:
      - {name: walls, points: [[0.0, 0.0], [30.0, 0.0], [30.0, 20.0], [0.0, 20.0]], closed: true}
    boxes:
      # pillars 0.4 m square on a 7 m x 10 m grid
      - {name: pillar_1, center: [5.0, 5.0], size: [0.4, 0.4]}
      - {name: pillar_2, center: [12.0, 5.0], size: [0.4, 0.4]}
      - {name: pillar_3, center: [19.0, 5.0], size: [0.4, 0.4]}
      - {name: pillar_4, center: [26.0, 5.0], size: [0.4, 0.4]}
      - {name: pillar_5, center: [5.0, 15.0], size: [0.4, 0.4]}
      - {name: pillar_6, center: [12.0, 15.0], size: [0.4, 0.4]}
      - {name: pillar_7, center: [19.0, 15.0], size: [0.4, 0.4]}
      - {name: pillar_8, center: [26.0, 15.0], size: [0.4, 0.4]}
  - name: racks
    # pallet racks 1.1 m deep, aisles 3.5 m wide between them
    boxes:
      - {name: rack_south, center: [11.0, 1.0], size: [16.0, 1.1]}
      - {name: rack_middle_a, center: [8.0, 8.2], size: [10.0, 1.1]}
      - {name: rack_middle_b, center: [8.0, 11.8], size: [10.0, 1.1]}
      - {name: rack_north, center: [13.0, 19.0], size: [18.0, 1.1]}
  - name: dock
    # Origin on the station's face at the robot's goal line; local x points from the hall into the station.
    pose: [28.8, 10.0, 0.0]
    polylines:
      - name: face_with_notch
        points: [[1.2, -1.2], [0.0, -1.2], [0.0, 0.25], [0.08, 0.25], [0.08, 0.55], [0.0, 0.55], [0.0, 1.2],
                 [1.2, 1.2]]
    boxes:
      - {name: bollard_right, center: [-0.25, -1.6], size: [0.2, 0.2]}
      - {name: bollard_left, center: [-0.25, 1.75], size: [0.2, 0.2]}
