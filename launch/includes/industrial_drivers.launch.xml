<?xml version="1.0"?>
<!-- The industrial robot's drivers (industrial.launch.xml includes it with sim:=false, passing all its
     args): a driver per scanner of config/scan_combiner_industrial.yaml (industrial_scanner.launch.xml:
     scanner_driver's node in the namespace <name>, publishing /<name>/scan in the frame <name>, the names
     the combiner's ~scanners take) and, with base_launch, the base's driver, which obeys `cmd_vel` (here
     remapped to the cmd_vel arg, the controller's) and publishes /odom. -->
<launch>
  <!-- cob_sick_s300 (the S300, RS-422), sick_safetyscanners (microScan3 / nanoScan3), sick_scan_xd (TiM7xxS and
       SICK's other LiDARs) or urg_node (Hokuyo UST-10LX) -->
  <arg name="scanner_driver" default="cob_sick_s300"/>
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
  <!-- the base's driver: a launch file ($(find my_robot)/launch/base.launch) whose base obeys cmd_vel and
       publishes /odom; '': none started here (the robot's own bringup runs it) -->
  <arg name="base_launch" default=""/>
  <arg name="cmd_vel" default="/mobile_base/commands/velocity"/>  <!-- the controller's Twist topic -->

  <!-- A typo (scanner_driver:=sick_s300) stops the launch naming the choices instead of starting no scanner:
       roslaunch says "arg '<this text>' is not defined". -->
  <arg name="checked_scanner_driver" value="$(eval scanner_driver if scanner_driver in ('cob_sick_s300', 'sick_safetyscanners', 'sick_scan_xd', 'urg_node') else arg('scanner_driver:=' + scanner_driver + ' is not one of cob_sick_s300, sick_safetyscanners, sick_scan_xd, urg_node'))"/>

  <include file="$(find laser_node)/launch/includes/industrial_scanner.launch.xml">
    <arg name="name" value="laser_front_left"/>
    <arg name="port" value="$(arg front_left_port)"/>
    <arg name="ip" value="$(arg front_left_ip)"/>
    <arg name="driver" value="$(arg checked_scanner_driver)"/>
    <arg name="host_ip" value="$(arg host_ip)"/>
    <arg name="sick_scan_type" value="$(arg sick_scan_type)"/>
    <arg name="scanner_params" value="$(arg scanner_params)"/>
  </include>
  <include file="$(find laser_node)/launch/includes/industrial_scanner.launch.xml">
    <arg name="name" value="laser_front_right"/>
    <arg name="port" value="$(arg front_right_port)"/>
    <arg name="ip" value="$(arg front_right_ip)"/>
    <arg name="driver" value="$(arg checked_scanner_driver)"/>
    <arg name="host_ip" value="$(arg host_ip)"/>
    <arg name="sick_scan_type" value="$(arg sick_scan_type)"/>
    <arg name="scanner_params" value="$(arg scanner_params)"/>
  </include>
  <include file="$(find laser_node)/launch/includes/industrial_scanner.launch.xml">
    <arg name="name" value="laser_rear_right"/>
    <arg name="port" value="$(arg rear_right_port)"/>
    <arg name="ip" value="$(arg rear_right_ip)"/>
    <arg name="driver" value="$(arg checked_scanner_driver)"/>
    <arg name="host_ip" value="$(arg host_ip)"/>
    <arg name="sick_scan_type" value="$(arg sick_scan_type)"/>
    <arg name="scanner_params" value="$(arg scanner_params)"/>
  </include>
  <include file="$(find laser_node)/launch/includes/industrial_scanner.launch.xml">
    <arg name="name" value="laser_rear_left"/>
    <arg name="port" value="$(arg rear_left_port)"/>
    <arg name="ip" value="$(arg rear_left_ip)"/>
    <arg name="driver" value="$(arg checked_scanner_driver)"/>
    <arg name="host_ip" value="$(arg host_ip)"/>
    <arg name="sick_scan_type" value="$(arg sick_scan_type)"/>
    <arg name="scanner_params" value="$(arg scanner_params)"/>
  </include>
  <!-- The base obeys `cmd_vel` (interface.md "Industrial robot": remappable): here the controller's topic. -->
  <group if="$(eval base_launch != '')">
    <remap from="cmd_vel" to="$(arg cmd_vel)"/>
    <include file="$(arg base_launch)"/>
  </group>
</launch>
