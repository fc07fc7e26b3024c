<?xml version="1.0"?>
<package format="3">
  <name>laser_node</name>
  <version>0.1.0</version>
  <description>
    Precise docking of a mobile robot into a right-angle dock with two 2D laser
    scanners: ICP extrinsic calibration, a real-time combined cloud, ICP of a
    reference scan onto it, and a controller that drives the robot to the goal
    to millimetres. After "Precise docking of mobile robot with laser scanners"
    (CTU, 2019).
  </description>
  <maintainer email="dev@laser-node.invalid">laser_node developers</maintainer>
  <license>BSD</license>

  <!-- Every key rosdep installs by default resolves in the rosdep database Debian ships (python3-rosdep2's
       debian.yaml), or is a Debian package of deps/apt.txt, or (eigen, libpcl-all-dev) is rosdep's
       base.yaml key of one: test/test_packaging.py checks it. -->
  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <!-- the ICP binding (laser_node._icp): PCL, Eigen, the nanoflann k-d tree, pybind11 -->
  <build_depend>libpcl-all-dev</build_depend>
  <build_depend>eigen</build_depend>
  <build_depend>libnanoflann-dev</build_depend>
  <build_depend>pybind11-dev</build_depend>
  <build_depend>python3-dev</build_depend>

  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>actionlib_msgs</depend>
  <depend>dynamic_reconfigure</depend>

  <exec_depend>message_runtime</exec_depend>
  <exec_depend>genpy</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <!-- the navigation interface (MoveBaseAction): the simulator's stand-in serves it -->
  <exec_depend>move_base_msgs</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <exec_depend>message_filters</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>diagnostic_updater</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- the experiments executable starts roscore, roslaunch, rosparam and rosrun -->
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rosmaster</exec_depend>
  <exec_depend>rosparam</exec_depend>
  <exec_depend>rosbash</exec_depend>
  <exec_depend>rospack</exec_depend>

  <!-- The robot's drivers, optional: drivers.launch starts the two chosen with scanner_driver:= and
       base_driver:=. rosdep cannot resolve them on Debian, so it installs them only when told which
       (LASER_NODE_SCANNER_DRIVER=urg_node LASER_NODE_BASE_DRIVER=kobuki_node rosdep install ...);
       the README ("Packaging") says how a robot gets them otherwise. -->
  <exec_depend condition="$LASER_NODE_SCANNER_DRIVER == hokuyo_node">hokuyo_node</exec_depend>
  <exec_depend condition="$LASER_NODE_SCANNER_DRIVER == urg_node">urg_node</exec_depend>
  <!-- the industrial robot's (docking.launch robot:=industrial scanner_driver:=...) -->
  <exec_depend condition="$LASER_NODE_SCANNER_DRIVER == cob_sick_s300">cob_sick_s300</exec_depend>
  <exec_depend condition="$LASER_NODE_SCANNER_DRIVER == sick_safetyscanners">sick_safetyscanners</exec_depend>
  <exec_depend condition="$LASER_NODE_SCANNER_DRIVER == sick_scan_xd">sick_scan_xd</exec_depend>
  <exec_depend condition="$LASER_NODE_BASE_DRIVER == turtlebot_bringup">turtlebot_bringup</exec_depend>
  <exec_depend condition="$LASER_NODE_BASE_DRIVER == kobuki_node">kobuki_node</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <!-- test_packaging.py reads rosdep's Debian database -->
  <test_depend>python3-rosdep</test_depend>
  <!-- the rviz test: a real X server and a screenshot of it -->
  <test_depend>xvfb</test_depend>
  <test_depend>python3-pil</test_depend>
</package>
