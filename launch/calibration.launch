<?xml version="1.0"?>
<!-- Calibration at the goal: the drivers (or the simulator with sim:=true, or
     nothing with drivers:=false), then laser_calibration. -->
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
  <arg name="initial_yaw" default="3.92699"/>                <!-- [rad] 225 deg -->
  <arg name="reference_radius" default="0.8"/>               <!-- [m] -->
  <arg name="cycles" default="0"/>                           <!-- 0: the default length (until the target 1-sigma, then exits) -->
  <arg name="save_transform" default="true"/>
  <arg name="report_file" default=""/>                       <!-- '': calibration_report.yaml next to transform_file -->
  <arg name="poses" default="1"/>                            <!-- static poses fitted together; 1: the thesis' single pose -->
  <arg name="output" default="screen"/>

  <include file="$(find laser_node)/launch/drivers.launch">
    <arg name="sim" value="$(arg sim)"/>
    <arg name="drivers" value="$(arg drivers)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="world" value="$(arg world)"/>
    <arg name="left_port" value="$(arg left_port)"/>
    <arg name="right_port" value="$(arg right_port)"/>
  </include>

  <node pkg="laser_node" type="calibration" name="laser_calibration" output="$(arg output)"
        required="true">
    <rosparam file="$(find laser_node)/config/calibration.yaml" command="load"/>
    <param name="transform_file" value="$(arg transform_file)"/>
    <param name="reference_file" value="$(arg reference_file)"/>
    <rosparam param="left_to_base" subst_value="true">$(arg left_to_base)</rosparam>
    <param name="initial_yaw" value="$(arg initial_yaw)"/>
    <param name="reference_radius" value="$(arg reference_radius)"/>
    <param name="cycles" value="$(arg cycles)"/>
    <param name="save_transform" value="$(arg save_transform)"/>
    <param name="report_file" value="$(arg report_file)"/>
    <param name="poses" value="$(arg poses)"/>
  </node>
</launch>
