"""laser_node core: the docking maths, free of rospy (numpy and the PCL binding).

The ROS nodes (laser_node_ros) hold parameters, topics and timers and call
these modules; the tests and benchmarks call them directly.

Modules:
  geometry     SE(2) poses <-> 4x4 homogeneous matrices, applying them to points
  mounting     the scanners' mountings as TF and a URDF give them, and back
  scan         LaserScan ranges -> points (drops inf, NaN and driver error codes); a scan's sanity check
  cloud        PointCloud2 <-> numpy (x, y, z float32, the scanner label)
  files        transform.txt read/write, default file locations, atomic writes
  icp          the PCL ICP binding (laser_node._icp, point-to-point and point-to-line), PCD files
  lines        straight segments of an ordered scan, the line model the calibration fits to
  params       Param rows: a parameter's default, unit, range and doc; values checked against them
  pairing      which scans of the scanners (two, left and right, or N) become one combined cloud (thesis 4.2)
  combiner     the scans in base_footprint, cropped, the robot's own body dropped; optionally time-correct (thesis 4.2)
  calibration  the scanners' extrinsic calibration and the reference scan (thesis 4.1), one module per stage
  aligner      the goal seen from the robot: ICP of the reference onto each combined cloud (thesis 4.3)
  controller   the docking regulations (thesis 4.4) behind one interface: the thesis', the precise, the holonomic
  motion       odometry moves (turns, straight lines, holonomic pose moves) under one set of limits; the staging geometry
  docking      Dock and Undock goals: retries, deadlines, the obstacle check
  docks        the dock database: a folder per taught dock, and teaching one
  health       OK / WARN / ERROR of the pipeline from its numbers, in words a person acts on
  tuning       which parameters dynamic_reconfigure may change, and how a change is checked
  markers      what rviz shows of a docking: goal, staging pose, dock outline, state
  pipeline     every node's parameter table and the factories of the core objects
  evaluation   docking experiments: start poses, final errors, tables and the report
  figures      the experiments' figures (matplotlib, no display)
  sim          the simulator's world, scanners and base, and the pipeline in one process (no ROS)
"""
# In a catkin devel space the compiled laser_node._icp and the generated
# laser_node.msg live in devel/, this source in src/: whichever of the two is
# imported first must see the other's modules too.
__path__ = __import__('pkgutil').extend_path(__path__, __name__)
