<?xml version="1.0"?>
<!-- Docking: the drivers (two hokuyo_node + TurtleBot base), or the simulator
     with sim:=true, or neither with drivers:=false; then pipeline.launch. -->
<launch>
  <arg name="sim" default="false"/>
  <arg name="drivers" default="true"/>
  <arg name="rviz" default="false"/>
  <arg name="world" default="$(find laser_node)/config/worlds/thesis_dock.yaml"/>
  <arg name="left_port" default="/dev/ttyACM0"/>
  <arg name="right_port" default="/dev/ttyACM1"/>
  <arg name="transform_file" default="$(env HOME)/.ros/laser_node/transform.txt"/>
  <arg name="reference_file" default="$(env HOME)/.ros/laser_node/reference.pcd"/>
  <arg name="left_to_base" default="[0.10, 0.10, 1.1781]"/>  <!-- [m, m, rad] -->
  <arg name="crop_radius" default="2.0"/>                    <!-- [m] -->
  <arg name="profile" default="precise"/>                    <!-- precise or thesis -->
  <arg name="fitness_threshold" default=""/>                 <!-- [m^2] '' = the profile's (config/controller*.yaml) -->
  <arg name="autostart" default="false"/>                    <!-- true: dock at once (the thesis' experiment) -->
  <arg name="output" default="screen"/>

  <include file="$(find laser_node)/launch/drivers.launch">
    <arg name="sim" value="$(arg sim)"/>
    <arg name="drivers" value="$(arg drivers)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="world" value="$(arg world)"/>
    <arg name="left_port" value="$(arg left_port)"/>
    <arg name="right_port" value="$(arg right_port)"/>
  </include>

  <include file="$(find laser_node)/launch/pipeline.launch">
    <arg name="transform_file" value="$(arg transform_file)"/>
    <arg name="reference_file" value="$(arg reference_file)"/>
    <arg name="left_to_base" value="$(arg left_to_base)"/>
    <arg name="crop_radius" value="$(arg crop_radius)"/>
    <arg name="profile" value="$(arg profile)"/>
    <arg name="fitness_threshold" value="$(arg fitness_threshold)"/>
    <arg name="autostart" value="$(arg autostart)"/>
    <arg name="output" value="$(arg output)"/>
  </include>
</launch>
