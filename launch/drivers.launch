<?xml version="1.0"?>
<!-- The robot side: two URG-04LX (hokuyo_node or urg_node) and the TurtleBot 2 (Kobuki) base
     (turtlebot_bringup or kobuki_node), or with sim:=true the laser_node simulator on the same
     topics, or with drivers:=false nothing (a bag or an outside simulator provides the topics).
     Whatever starts here publishes /laser_left/scan and /laser_right/scan (frames laser_left,
     laser_right) and /odom, and obeys /mobile_base/commands/velocity. -->
<launch>
  <arg name="sim" default="false"/>                   <!-- true: the laser_node simulator instead of the robot -->
  <arg name="drivers" default="true"/>                <!-- false: start nothing here (bag, outside simulator) -->
  <arg name="rviz" default="false"/>                  <!-- true: rviz with launch/docking.rviz -->
  <arg name="world" default="$(find laser_node)/config/worlds/thesis_dock.yaml"/>  <!-- sim:=true: the world -->
  <arg name="left_port" default="/dev/ttyACM0"/>      <!-- laser_left's serial device -->
  <arg name="right_port" default="/dev/ttyACM1"/>     <!-- laser_right's serial device -->
  <!-- hokuyo_node (the thesis' driver) or urg_node (its maintained successor for the same scanners) -->
  <arg name="scanner_driver" default="hokuyo_node"/>
  <!-- turtlebot_bringup (minimal.launch: the base, its velocity mux and the TurtleBot's URDF) or
       kobuki_node (minimal.launch: the Kobuki base alone, for a robot that brings its own URDF) -->
  <arg name="base_driver" default="turtlebot_bringup"/>

  <!-- A typo (scanner_driver:=urg) stops the launch naming the choices instead of starting no scanner:
       roslaunch says "arg '<this text>' is not defined". -->
  <arg name="checked_scanner_driver" value="$(eval scanner_driver if scanner_driver in ('hokuyo_node', 'urg_node') else arg('scanner_driver:=' + scanner_driver + ' is not one of hokuyo_node, urg_node'))"/>
  <arg name="checked_base_driver" value="$(eval base_driver if base_driver in ('turtlebot_bringup', 'kobuki_node') else arg('base_driver:=' + base_driver + ' is not one of turtlebot_bringup, kobuki_node'))"/>

  <group if="$(arg drivers)">
    <group if="$(arg sim)">
      <include file="$(find laser_node)/launch/simulator.launch">
        <arg name="world" value="$(arg world)"/>
        <arg name="rviz" value="$(arg rviz)"/>
      </include>
    </group>

    <group unless="$(arg sim)">
      <include file="$(find laser_node)/launch/includes/scanner.launch.xml">
        <arg name="side" value="left"/>
        <arg name="port" value="$(arg left_port)"/>
        <arg name="driver" value="$(arg checked_scanner_driver)"/>
      </include>
      <include file="$(find laser_node)/launch/includes/scanner.launch.xml">
        <arg name="side" value="right"/>
        <arg name="port" value="$(arg right_port)"/>
        <arg name="driver" value="$(arg checked_scanner_driver)"/>
      </include>
      <!-- Both bases run the kobuki_node nodelet `mobile_base`: it obeys mobile_base/commands/velocity
           and both minimal.launch remap its mobile_base/odom to /odom, the contract's names. -->
      <include if="$(eval checked_base_driver == 'turtlebot_bringup')"
               file="$(find turtlebot_bringup)/launch/minimal.launch"/>
      <include if="$(eval checked_base_driver == 'kobuki_node')" file="$(find kobuki_node)/launch/minimal.launch"/>
      <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find laser_node)/launch/docking.rviz"/>
    </group>
  </group>
</launch>
