<?xml version="1.0"?>
<!-- Calibration at the goal: the drivers (or the simulator with sim:=true, or
     nothing with drivers:=false), then laser_calibration. robot:=industrial: the four-scanner robot's
     drivers or simulator (launch/includes/industrial_robot.launch.xml) and the joint calibration. -->
<launch>
  <!-- The robot side (drivers.launch says more) -->
  <arg name="sim" default="false"/>                   <!-- true: the laser_node simulator instead of the robot -->
  <arg name="drivers" default="true"/>                <!-- false: no drivers, no simulator (bag, outside simulator) -->
  <arg name="rviz" default="false"/>                  <!-- true: rviz with launch/docking.rviz -->
  <arg name="world" default="$(find laser_node)/config/worlds/thesis_dock.yaml"/>  <!-- sim:=true: the world -->
  <arg name="left_port" default="/dev/ttyACM0"/>      <!-- laser_left's serial device -->
  <arg name="right_port" default="/dev/ttyACM1"/>     <!-- laser_right's serial device -->
  <arg name="base_driver" default="turtlebot_bringup"/>  <!-- turtlebot_bringup or kobuki_node -->
  <arg name="transform_file" default="$(env HOME)/.ros/laser_node/transform.txt"/>  <!-- right -> left 4x4 -->
  <arg name="reference_file" default="$(env HOME)/.ros/laser_node/reference.pcd"/>  <!-- the dock from the goal -->
  <arg name="left_to_base" default="[0.10, 0.10, 1.1781]"/>  <!-- [m, m, rad] -->
  <!-- true: laser_left's mounting from TF (base_footprint -> laser_left: the robot's URDF), not left_to_base -->
  <arg name="use_tf" default="false"/>
  <!-- true: the saved mounting on /tf_static (base_footprint -> laser_right, and -> laser_left unless
       use_tf); leave false where the robot's URDF publishes those joints already -->
  <arg name="publish_tf" default="false"/>
  <arg name="initial_yaw" default="3.92699"/>                <!-- [rad] 225 deg -->
  <arg name="reference_radius" default="0.8"/>               <!-- [m] (two scanners; the scanners file sets its own) -->
  <arg name="cycles" default="0"/>                           <!-- 0: the default length (until the target 1-sigma, then exits) -->
  <arg name="save_transform" default="true"/>                 <!-- false: keep the transform, take a new reference -->
  <arg name="report_file" default=""/>                       <!-- '': calibration_report.yaml next to transform_file -->
  <arg name="poses" default="1"/>                            <!-- static poses fitted together; 1: the thesis' single pose (two scanners; the scanners file sets its own) -->
  <arg name="output" default="screen"/>                     <!-- the nodes' output: screen or log -->
  <!-- turtlebot: the two scanners, transform.txt; industrial: the scanners of config/calibration_industrial.yaml
       calibrated together (laser_node.calibration.joint), mountings.yaml -->
  <arg name="robot" default="turtlebot"/>
  <!-- turtlebot: hokuyo_node (default) or urg_node; industrial: cob_sick_s300 (default), sick_safetyscanners,
       sick_scan_xd or urg_node -->
  <arg name="scanner_driver" default="$(eval 'cob_sick_s300' if robot == 'industrial' else 'hokuyo_node')"/>
  <!-- a YAML loaded last (its rows win over the args above): ~scanners and the settings of their robot; '' = the
       robot's (robot:=industrial: config/calibration_industrial.yaml) -->
  <arg name="scanners_file" default=""/>
  <arg name="mountings_file" default="$(env HOME)/.ros/laser_node/mountings.yaml"/>  <!-- with ~scanners -->
  <arg name="industrial_world" default="$(find laser_node)/config/worlds/industrial_hall.yaml"/>  <!-- robot:=industrial sim:=true -->
  <!-- robot:=industrial sim:=false: its scanners' devices (launch/includes/industrial_drivers.launch.xml says more) -->
  <arg name="front_left_port" default="/dev/ttyUSB0"/>   <!-- cob_sick_s300: each scanner's serial device -->
  <arg name="front_right_port" default="/dev/ttyUSB1"/>
  <arg name="rear_right_port" default="/dev/ttyUSB2"/>
  <arg name="rear_left_port" default="/dev/ttyUSB3"/>
  <arg name="front_left_ip" default="192.168.1.11"/>     <!-- the Ethernet drivers: each scanner's IPv4 address -->
  <arg name="front_right_ip" default="192.168.1.12"/>
  <arg name="rear_right_ip" default="192.168.1.13"/>
  <arg name="rear_left_ip" default="192.168.1.14"/>
  <arg name="host_ip" default="192.168.1.9"/>            <!-- sick_safetyscanners: this computer's address -->
  <arg name="sick_scan_type" default="sick_tim_7xxS"/>   <!-- sick_scan_xd: its ~scanner_type -->
  <arg name="scanner_params" default=""/>                <!-- a YAML of the driver's other settings; '': none -->
  <arg name="base_launch" default=""/>                   <!-- the base driver's launch file; '': none -->
  <arg name="joint" value="$(eval robot == 'industrial' or scanners_file != '')"/>
  <arg name="checked_robot" value="$(eval robot if robot in ('turtlebot', 'industrial') else arg('robot:=' + robot + ' is not one of turtlebot, industrial'))"/>

  <include if="$(eval checked_robot == 'industrial')" file="$(find laser_node)/launch/includes/industrial_robot.launch.xml">
    <arg name="sim" value="$(arg sim)"/>
    <arg name="drivers" value="$(arg drivers)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="world" value="$(arg industrial_world)"/>
    <arg name="output" value="$(arg output)"/>
    <arg name="scanner_driver" value="$(arg scanner_driver)"/>
    <arg name="front_left_port" value="$(arg front_left_port)"/>
    <arg name="front_right_port" value="$(arg front_right_port)"/>
    <arg name="rear_right_port" value="$(arg rear_right_port)"/>
    <arg name="rear_left_port" value="$(arg rear_left_port)"/>
    <arg name="front_left_ip" value="$(arg front_left_ip)"/>
    <arg name="front_right_ip" value="$(arg front_right_ip)"/>
    <arg name="rear_right_ip" value="$(arg rear_right_ip)"/>
    <arg name="rear_left_ip" value="$(arg rear_left_ip)"/>
    <arg name="host_ip" value="$(arg host_ip)"/>
    <arg name="sick_scan_type" value="$(arg sick_scan_type)"/>
    <arg name="scanner_params" value="$(arg scanner_params)"/>
    <arg name="base_launch" value="$(arg base_launch)"/>
  </include>

  <include if="$(eval checked_robot == 'turtlebot')" file="$(find laser_node)/launch/drivers.launch">
    <arg name="sim" value="$(arg sim)"/>
    <arg name="drivers" value="$(arg drivers)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="world" value="$(arg world)"/>
    <arg name="left_port" value="$(arg left_port)"/>
    <arg name="right_port" value="$(arg right_port)"/>
    <arg name="scanner_driver" value="$(arg scanner_driver)"/>
    <arg name="base_driver" value="$(arg base_driver)"/>
  </include>

  <node pkg="laser_node" type="calibration" name="laser_calibration" output="$(arg output)"
        required="true">
    <rosparam file="$(find laser_node)/config/calibration.yaml" command="load"/>
    <param name="transform_file" value="$(arg transform_file)"/>
    <param name="reference_file" value="$(arg reference_file)"/>
    <rosparam param="left_to_base" subst_value="true">$(arg left_to_base)</rosparam>
    <param name="use_tf" value="$(arg use_tf)"/>
    <param name="publish_tf" value="$(arg publish_tf)"/>
    <param name="initial_yaw" value="$(arg initial_yaw)"/>
    <param name="reference_radius" value="$(arg reference_radius)" unless="$(arg joint)"/>
    <param name="cycles" value="$(arg cycles)"/>
    <param name="save_transform" value="$(arg save_transform)"/>
    <param name="report_file" value="$(arg report_file)"/>
    <param name="poses" value="$(arg poses)" unless="$(arg joint)"/>
    <param name="mountings_file" value="$(arg mountings_file)"/>
    <rosparam if="$(eval robot == 'industrial' and scanners_file == '')" command="load"
              file="$(find laser_node)/config/calibration_industrial.yaml"/>
    <rosparam if="$(eval scanners_file != '')" file="$(arg scanners_file)" command="load"/>
  </node>
</launch>
