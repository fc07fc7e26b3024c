"""laser_node core: the docking maths, free of rospy.

Modules:
  geometry  SE(2) poses <-> 4x4 homogeneous matrices, applying them to points
  scan      LaserScan ranges -> points (drops inf, NaN and driver error codes)
  cloud     PointCloud2 <-> numpy (x, y, z float32)
  files     transform.txt read/write, atomic writes
  icp       the PCL ICP binding (point-to-point and point-to-line)
  sim       the simulator's world, scanners and base (no ROS)
"""

# In a catkin devel space the compiled laser_node._icp and the generated
# laser_node.msg live in devel/, this source in src/: whichever of the two is
# imported first must see the other's modules too.
__path__ = __import__('pkgutil').extend_path(__path__, __name__)
