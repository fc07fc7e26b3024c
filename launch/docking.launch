<?xml version="1.0"?>
<!-- Docking: the drivers (two scanners + the Kobuki base: drivers.launch), or the simulator
     with sim:=true, or neither with drivers:=false; then pipeline.launch.
     robot:=industrial: the four-scanner mecanum robot instead (launch/includes/industrial.launch.xml:
     its simulator with sim:=true or its drivers, the pipeline with its YAMLs and the holonomic profile); of
     the args below it takes sim, drivers, rviz, reference_file, docks_dir, mountings_file, autostart, output
     and scanner_driver, and the industrial ones. -->
<launch>
  <arg name="robot" default="turtlebot"/>             <!-- turtlebot (two URG-04LX, Kobuki) or industrial -->
  <arg name="checked_robot" value="$(eval robot if robot in ('turtlebot', 'industrial') else arg('robot:=' + robot + ' is not one of turtlebot, industrial'))"/>
  <arg name="industrial_world" default="$(find laser_node)/config/worlds/industrial_hall.yaml"/>  <!-- robot:=industrial sim:=true -->
  <!-- robot:=industrial sim:=false: its scanners' devices (launch/includes/industrial.launch.xml says more) -->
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
  <!-- The robot side (drivers.launch says more) -->
  <arg name="sim" default="false"/>                   <!-- true: the laser_node simulator instead of the robot -->
  <arg name="drivers" default="true"/>                <!-- false: no drivers, no simulator (bag, outside simulator) -->
  <arg name="rviz" default="false"/>                  <!-- true: rviz with launch/docking.rviz -->
  <arg name="world" default="$(find laser_node)/config/worlds/thesis_dock.yaml"/>  <!-- sim:=true: the world -->
  <arg name="left_port" default="/dev/ttyACM0"/>      <!-- laser_left's serial device -->
  <arg name="right_port" default="/dev/ttyACM1"/>     <!-- laser_right's serial device -->
  <!-- turtlebot: hokuyo_node (default) or urg_node; industrial: cob_sick_s300 (default), sick_safetyscanners,
       sick_scan_xd or urg_node -->
  <arg name="scanner_driver" default="$(eval 'cob_sick_s300' if robot == 'industrial' else 'hokuyo_node')"/>
  <arg name="base_driver" default="turtlebot_bringup"/>  <!-- turtlebot_bringup or kobuki_node -->
  <arg name="transform_file" default="$(env HOME)/.ros/laser_node/transform.txt"/>  <!-- right -> left 4x4 -->
  <arg name="reference_file" default="$(env HOME)/.ros/laser_node/reference.pcd"/>  <!-- the dock from the goal -->
  <arg name="docks_dir" default="$(env HOME)/.ros/laser_node/docks"/>  <!-- the named docks Teach writes -->
  <!-- robot:=industrial: the joint calibration's mountings of its scanners (calibration.launch robot:=industrial) -->
  <arg name="mountings_file" default="$(env HOME)/.ros/laser_node/mountings.yaml"/>
  <arg name="left_to_base" default="[0.10, 0.10, 1.1781]"/>  <!-- [m, m, rad] -->
  <!-- true: laser_left's mounting from TF (base_footprint -> laser_left: the robot's URDF), not left_to_base -->
  <arg name="use_tf" default="false"/>
  <arg name="crop_radius" default="2.0"/>                    <!-- [m] -->
  <arg name="profile" default="precise"/>                    <!-- precise, thesis or holonomic -->
  <arg name="fitness_threshold" default=""/>                 <!-- [m^2] '' = the profile's (config/controller*.yaml) -->
  <arg name="autostart" default="false"/>                    <!-- true: dock at once (the thesis' experiment) -->
  <arg name="output" default="screen"/>                     <!-- the nodes' output: screen or log -->

  <include if="$(eval checked_robot == 'industrial')" file="$(find laser_node)/launch/includes/industrial.launch.xml">
    <arg name="sim" value="$(arg sim)"/>
    <arg name="drivers" value="$(arg drivers)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="world" value="$(arg industrial_world)"/>
    <arg name="reference_file" value="$(arg reference_file)"/>
    <arg name="docks_dir" value="$(arg docks_dir)"/>
    <arg name="mountings_file" value="$(arg mountings_file)"/>
    <arg name="autostart" value="$(arg autostart)"/>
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

  <group if="$(eval checked_robot == 'turtlebot')">
  <include file="$(find laser_node)/launch/drivers.launch">
    <arg name="sim" value="$(arg sim)"/>
    <arg name="drivers" value="$(arg drivers)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="world" value="$(arg world)"/>
    <arg name="left_port" value="$(arg left_port)"/>
    <arg name="right_port" value="$(arg right_port)"/>
    <arg name="scanner_driver" value="$(arg scanner_driver)"/>
    <arg name="base_driver" value="$(arg base_driver)"/>
  </include>

  <include file="$(find laser_node)/launch/pipeline.launch">
    <arg name="transform_file" value="$(arg transform_file)"/>
    <arg name="reference_file" value="$(arg reference_file)"/>
    <arg name="docks_dir" value="$(arg docks_dir)"/>
    <arg name="left_to_base" value="$(arg left_to_base)"/>
    <arg name="use_tf" value="$(arg use_tf)"/>
    <arg name="crop_radius" value="$(arg crop_radius)"/>
    <arg name="profile" value="$(arg profile)"/>
    <arg name="fitness_threshold" value="$(arg fitness_threshold)"/>
    <arg name="autostart" value="$(arg autostart)"/>
    <arg name="output" value="$(arg output)"/>
  </include>
  </group>
</launch>
