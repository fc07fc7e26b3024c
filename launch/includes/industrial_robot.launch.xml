<?xml version="1.0"?>
<!-- The industrial robot's side (industrial.launch.xml and calibration.launch robot:=industrial include it):
     with sim:=true the laser_node simulator as that robot (config/simulator_industrial.yaml over
     simulator.yaml, its world and base kept); with sim:=false a driver per scanner and, with base_launch,
     the base's driver (industrial_drivers.launch.xml says more; it gets every arg of this file);
     drivers:=false: neither. -->
<launch>
  <arg name="sim" default="false"/>         <!-- true: the simulator as the industrial robot -->
  <arg name="drivers" default="true"/>      <!-- false: neither drivers nor simulator (a bag, an outside simulator) -->
  <arg name="rviz" default="false"/>
  <arg name="world" default="$(find laser_node)/config/worlds/industrial_hall.yaml"/>  <!-- sim:=true -->
  <arg name="seed" default="-1"/>           <!-- sim:=true: the robot's drawn errors (-1: the clock's) -->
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

  <group if="$(arg drivers)">
    <include if="$(arg sim)" file="$(find laser_node)/launch/simulator.launch">
      <arg name="robot_config" value="$(find laser_node)/config/simulator_industrial.yaml"/>
      <arg name="world" value="$(arg world)"/>
      <arg name="seed" value="$(arg seed)"/>
      <arg name="rviz" value="$(arg rviz)"/>
      <arg name="output" value="$(arg output)"/>
    </include>

    <include unless="$(arg sim)" file="$(find laser_node)/launch/includes/industrial_drivers.launch.xml"
             pass_all_args="true"/>
  </group>
</launch>
