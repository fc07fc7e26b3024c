"""laser_node core: the docking maths, free of rospy.

Modules:
  geometry  SE(2) poses <-> 4x4 homogeneous matrices, applying them to points
  scan      LaserScan ranges -> points (drops inf, NaN and driver error codes)
  cloud     PointCloud2 <-> numpy (x, y, z float32)
  files     transform.txt read/write, atomic writes
  icp       the PCL ICP binding (point-to-point and point-to-line)
  sim       the simulator's world, scanners and base (no ROS)
"""
