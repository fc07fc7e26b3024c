# industrial_hall_6m: laser_node simulator world (format: src/laser_node/sim/world.py) for the thesis'
# ~6 m transport robot: run it with config/simulator_industrial.yaml and footprint: [6.0, 2.0], the
# scanners at the corners [+-3.0, +-1.0] (yaw +-45 deg, +-135 deg), wheel_base: 4.5, wheel_separation: 1.7.
name: industrial_hall_6m
description: >
  A 60 m x 30 m hall with pillars and racks sized for a 6 m x 2 m robot, and a 7 m wide station
  with one notch (0.5 m wide, 0.12 m deep, off-centre) and bollards; the robot docks backing onto it.

# The robot centre 3.3 m in front of the face (its rear 0.3 m from it), facing away (yaw pi).
goal: [53.7, 15.0, 3.14159265]
initial_pose: [46.0, 13.0, 2.9]

groups:
  - name: hall
    polylines:
      - {name: walls, points: [[0.0, 0.0], [60.0, 0.0], [60.0, 30.0], [0.0, 30.0]], closed: true}
    boxes:
      - {name: pillar_1, center: [12.0, 7.0], size: [0.6, 0.6]}
      - {name: pillar_2, center: [27.0, 7.0], size: [0.6, 0.6]}
      - {name: pillar_3, center: [42.0, 7.0], size: [0.6, 0.6]}
      - {name: pillar_4, center: [12.0, 23.0], size: [0.6, 0.6]}
      - {name: pillar_5, center: [27.0, 23.0], size: [0.6, 0.6]}
      - {name: pillar_6, center: [42.0, 23.0], size: [0.6, 0.6]}
  - name: racks
    boxes:
      - {name: rack_south, center: [22.0, 1.0], size: [36.0, 1.2]}
      - {name: rack_middle, center: [18.0, 15.0], size: [20.0, 1.2]}
      - {name: rack_north, center: [26.0, 29.0], size: [40.0, 1.2]}
  - name: dock
    pose: [57.0, 15.0, 0.0]
    polylines:
      - name: face_with_notch
        points: [[3.0, -3.5], [0.0, -3.5], [0.0, 0.6], [0.12, 0.6], [0.12, 1.1], [0.0, 1.1], [0.0, 3.5],
                 [3.0, 3.5]]
    boxes:
      - {name: bollard_right, center: [-0.4, -4.2], size: [0.3, 0.3]}
      - {name: bollard_left, center: [-0.4, 4.6], size: [0.3, 0.3]}
