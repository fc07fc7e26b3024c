<?xml version="1.0"?>
<!-- The laser_node simulator in place of two hokuyo_node and kobuki_node:
     /laser_left/scan, /laser_right/scan, /odom, /ground_truth/pose, TF, obeying
     /mobile_base/commands/velocity; boxes put down and taken away with the services
     /NAME/put_box, /NAME/remove_box, what the body touches on /NAME/contact.
     Defaults: config/simulator.yaml.
     nav_standin:=true adds the navigation stack's stand-in (a move_base action server, not part of
     the package's runtime) and the map frame it needs (the simulator's ~map_frame map).
     roslaunch laser_node simulator.launch world:=no_dock.yaml rviz:=true
     roslaunch laser_node simulator.launch world:=floor.yaml nav_standin:=true -->
<launch>
  <arg name="world" default="$(find laser_node)/config/worlds/thesis_dock.yaml"/>  <!-- path, or a name in config/worlds/ -->
  <arg name="config" default="$(find laser_node)/config/simulator.yaml"/>
  <!-- a robot's config loaded over `config` (config/simulator_industrial.yaml); '': none -->
  <arg name="robot_config" default=""/>
  <arg name="initial_pose" default=""/>          <!-- "[x, y, yaw]" in world [m, m, rad]; empty: the world's -->
  <arg name="base_type" default=""/>             <!-- diff or omni; '': the configs' (simulator.yaml: diff) -->
  <arg name="error_codes" default="false"/>      <!-- no return as raw codes < range_min instead of +inf -->
  <arg name="range_noise" default="true"/>
  <arg name="exact" default="false"/>            <!-- true: the ideal robot (mountings as told, exact wheels) -->
  <arg name="publish_clock" default="false"/>    <!-- sets /use_sim_time for every node -->
  <arg name="speed_factor" default="1.0"/>       <!-- with publish_clock: x real time (3 recommended) -->
  <arg name="seed" default="-1"/>
  <arg name="params" default="{}"/>              <!-- any other ~params, e.g. "{wheel_slip_sigma: 0.0}" -->
  <arg name="node_name" default="simulator"/>    <!-- the ~set_pose topic is /NAME/set_pose, and so on -->
  <arg name="nav_standin" default="false"/>      <!-- the move_base stand-in (nav_standin) and map -> odom -->
  <arg name="nav_params" default="{}"/>          <!-- its ~params, e.g. "{refuse_goals: true}" -->
  <arg name="rviz" default="false"/>
  <arg name="output" default="screen"/>

  <param if="$(arg publish_clock)" name="/use_sim_time" value="true"/>

  <node pkg="laser_node" type="simulator" name="$(arg node_name)" output="$(arg output)" required="true">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam command="load" file="$(arg robot_config)" if="$(eval robot_config != '')"/>
    <!-- rosparam, not param: a node's <param> tags would win over the params arg below. -->
    <rosparam subst_value="true">
      world_file: $(arg world)
      error_codes: $(arg error_codes)
      range_noise: $(arg range_noise)
      exact: $(arg exact)
      publish_clock: $(arg publish_clock)
      speed_factor: $(arg speed_factor)
      seed: $(arg seed)
    </rosparam>
    <rosparam if="$(eval base_type != '')" subst_value="true">base_type: $(arg base_type)</rosparam>
    <rosparam if="$(eval initial_pose != '')" param="initial_pose" subst_value="true">$(arg initial_pose)</rosparam>
    <rosparam if="$(arg nav_standin)">map_frame: map</rosparam>
    <rosparam subst_value="true">$(arg params)</rosparam>
  </node>

  <node if="$(arg nav_standin)" pkg="laser_node" type="nav_standin" name="nav_standin" output="$(arg output)"
        required="true">
    <rosparam command="load" file="$(find laser_node)/config/nav_standin.yaml"/>
    <rosparam subst_value="true">
      world_file: $(arg world)
      map_frame: map
    </rosparam>
    <rosparam subst_value="true">$(arg nav_params)</rosparam>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find laser_node)/launch/docking.rviz"/>
</launch>
