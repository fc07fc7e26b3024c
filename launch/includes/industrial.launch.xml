<?xml version="1.0"?>
<!-- The industrial robot (docking.launch robot:=industrial): four S300-class safety scanners at the corners
     of a 2.0 m x 1.0 m mecanum base, docking from any side with the holonomic profile.
     The robot side (industrial_robot.launch.xml, which gets every arg of this file): with sim:=true the
     laser_node simulator as that robot; with sim:=false a driver per scanner of
     config/scan_combiner_industrial.yaml and, with base_launch, the base's driver.
     The pipeline: scan_combiner over the four scanners (scan_combiner_industrial.yaml; their mountings from
     `mountings_file` once the joint calibration wrote it, else as told there), the aligner with
     aligner_industrial.yaml (every scanner, acquisition all round), the controller with the holonomic profile
     and the industrial robot's body rows (controller_industrial.yaml: path check, Teach radii). -->
<launch>
  <arg name="sim" default="false"/>         <!-- true: the simulator as the industrial robot -->
  <arg name="drivers" default="true"/>      <!-- false: neither drivers nor simulator (a bag, an outside simulator) -->
  <arg name="rviz" default="false"/>
  <arg name="world" default="$(find laser_node)/config/worlds/industrial_hall.yaml"/>  <!-- sim:=true -->
  <arg name="seed" default="-1"/>           <!-- sim:=true: the robot's drawn errors (-1: the clock's) -->
  <arg name="mountings_file" default="$(env HOME)/.ros/laser_node/mountings.yaml"/>  <!-- the joint calibration's -->
  <arg name="reference_file" default="$(env HOME)/.ros/laser_node/reference.pcd"/>  <!-- the default dock -->
  <arg name="docks_dir" default="$(env HOME)/.ros/laser_node/docks"/>
  <arg name="autostart" default="false"/>   <!-- true: dock onto the default dock at once -->
  <arg name="cmd_vel" default="/mobile_base/commands/velocity"/>  <!-- what the base (or the simulator) obeys -->
  <arg name="output" default="screen"/>
  <!-- The robot's drivers (sim:=false) -->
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

  <include file="$(find laser_node)/launch/includes/industrial_robot.launch.xml" pass_all_args="true"/>

  <!-- Named scan_combiner: the controller's Teach reads scan_combiner/scanners and scan_combiner/mountings_file. -->
  <node pkg="laser_node" type="scan_combiner" name="scan_combiner" output="$(arg output)" required="true">
    <rosparam file="$(find laser_node)/config/scan_combiner.yaml" command="load"/>
    <rosparam file="$(find laser_node)/config/scan_combiner_industrial.yaml" command="load"/>
    <param name="mountings_file" value="$(arg mountings_file)"/>
  </node>

  <node pkg="laser_node" type="aligner" name="aligner" output="$(arg output)" required="true">
    <rosparam file="$(find laser_node)/config/aligner.yaml" command="load"/>
    <rosparam file="$(find laser_node)/config/aligner_industrial.yaml" command="load"/>
    <param name="reference_file" value="$(arg reference_file)"/>
  </node>

  <node pkg="laser_node" type="controller" name="controller" output="$(arg output)" required="true">
    <rosparam file="$(find laser_node)/config/controller_holonomic.yaml" command="load"/>
    <rosparam file="$(find laser_node)/config/controller_industrial.yaml" command="load"/>
    <param name="autostart" value="$(arg autostart)"/>
    <param name="reference_file" value="$(arg reference_file)"/>
    <param name="docks_dir" value="$(arg docks_dir)"/>
    <remap from="cmd_vel" to="$(arg cmd_vel)"/>
  </node>
</launch>
