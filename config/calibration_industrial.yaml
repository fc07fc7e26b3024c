# laser_calibration for the industrial robot (interface.md "Industrial robot"), loaded over
# config/calibration.yaml (calibration.launch robot:=industrial): four S300-class scanners at the corners
# of a 2.0 x 1.0 m base calibrated together (laser_node.calibration.joint), mountings.yaml written.
# The rows, their units and ranges: config/calibration.yaml.
# Each scanner's measured mounting (the guess); laser_front_left, the first, is the gauge: held as measured.
scanners:
  - {name: laser_front_left, pose: [1.0, 0.5, 0.785398163]}
  - {name: laser_front_right, pose: [1.0, -0.5, -0.785398163]}
  - {name: laser_rear_right, pose: [-1.0, -0.5, -2.356194490]}
  - {name: laser_rear_left, pose: [-1.0, 0.5, 2.356194490]}
# A hall: the nearest walls and racks are ~10 m away, the corners' circle is 1.12 m. The alignment and the
# reference reach the hall, the robot's own outline is left out.
calibration_radius: 12.0  # [m]
reference_radius: 12.0    # [m]
self_filter_radius: 1.15  # [m]
# Four S300s in the hall overlap by hundreds of pairs per pose; a scanner with fewer sees too little of what
# its neighbours see (a cover left on it, a board in front).
min_overlap_points: 300
# 25 Hz scanners: 100 scans (a cycle) are 4 s. A pose needs 20 scans to be kept when the robot turns on.
min_pose_scans: 20
# One pose at the hall's station leaves laser_front_right free along x (the side walls run along it): turn the
# robot in place ~20 deg between batches, three poses fitted together.
poses: 3
