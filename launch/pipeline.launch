<?xml version="1.0"?>
<!-- The docking pipeline: scan_combiner, aligner, controller. Starts no drivers:
     whatever publishes /laser_left/scan, /laser_right/scan and /odom and obeys
     /mobile_base/commands/velocity (real robot, simulator, bag) is the other side. -->
<launch>
  <arg name="transform_file" default="$(env HOME)/.ros/laser_node/transform.txt"/>
  <arg name="reference_file" default="$(env HOME)/.ros/laser_node/reference.pcd"/>
  <arg name="left_to_base" default="[0.10, 0.10, 1.1781]"/>  <!-- [m, m, rad] laser_left in base_footprint -->
  <arg name="use_tf" default="false"/>                       <!-- true: laser_left's mounting from TF instead -->
  <arg name="crop_radius" default="2.0"/>                    <!-- [m] -->
  <arg name="profile" default="precise"/>                    <!-- precise, thesis or holonomic -->
  <!-- [m^2] the controller's gate and the aligner's loss of track; '' = the profile's YAML (config/) -->
  <arg name="fitness_threshold" default=""/>
  <arg name="lost_fitness" default=""/>
  <!-- true: dock onto the default dock as soon as the pipeline runs (the thesis' experiment);
       false: the controller waits for Dock goals (its dock / undock / teach action servers) -->
  <arg name="autostart" default="false"/>
  <arg name="docks_dir" default="$(env HOME)/.ros/laser_node/docks"/>
  <arg name="cmd_vel" default="/mobile_base/commands/velocity"/>
  <!-- the charging / contact signal (~charging_type, config/controller.yaml); '': none, docked = within tolerance -->
  <arg name="charging_topic" default=""/>
  <arg name="controller_params" default="{}"/>               <!-- any other ~params of the controller -->
  <arg name="output" default="screen"/>

  <node pkg="laser_node" type="scan_combiner" name="scan_combiner" output="$(arg output)" required="true">
    <rosparam file="$(find laser_node)/config/scan_combiner.yaml" command="load"/>
    <param name="transform_file" value="$(arg transform_file)"/>
    <rosparam param="left_to_base" subst_value="true">$(arg left_to_base)</rosparam>
    <param name="use_tf" value="$(arg use_tf)"/>
    <param name="crop_radius" value="$(arg crop_radius)"/>
  </node>

  <node pkg="laser_node" type="aligner" name="aligner" output="$(arg output)" required="true">
    <rosparam file="$(find laser_node)/config/aligner.yaml" command="load"/>
    <rosparam file="$(find laser_node)/config/aligner_thesis.yaml" command="load" if="$(eval profile == 'thesis')"/>
    <param name="reference_file" value="$(arg reference_file)"/>
    <param name="lost_fitness" value="$(arg lost_fitness)" unless="$(eval lost_fitness == '')"/>
  </node>

  <node pkg="laser_node" type="controller" name="controller" output="$(arg output)" required="true">
    <rosparam file="$(find laser_node)/config/controller.yaml" command="load"
              unless="$(eval profile in ('thesis', 'holonomic'))"/>
    <!-- controller_thesis.yaml, controller_holonomic.yaml (its ~base holonomic: linear.y on cmd_vel) -->
    <rosparam file="$(find laser_node)/config/controller_$(arg profile).yaml" command="load"
              if="$(eval profile in ('thesis', 'holonomic'))"/>
    <!-- The profile itself too: the node refuses any other than precise, thesis or holonomic (a typo such
         as profile:=fast must not run the precise profile silently). -->
    <param name="profile" value="$(arg profile)"/>
    <param name="autostart" value="$(arg autostart)"/>
    <param name="transform_file" value="$(arg transform_file)"/>
    <param name="reference_file" value="$(arg reference_file)"/>
    <param name="docks_dir" value="$(arg docks_dir)"/>
    <rosparam param="left_to_base" subst_value="true">$(arg left_to_base)</rosparam>
    <param name="fitness_threshold" value="$(arg fitness_threshold)" unless="$(eval fitness_threshold == '')"/>
    <param name="charging_topic" value="$(arg charging_topic)"/>
    <rosparam subst_value="true">$(arg controller_params)</rosparam>
    <remap from="cmd_vel" to="$(arg cmd_vel)"/>
  </node>
</launch>
