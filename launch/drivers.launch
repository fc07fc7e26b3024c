<?xml version="1.0"?>
<!-- The robot side: two hokuyo_node and the TurtleBot 2 (Kobuki) base, or with
     sim:=true the laser_node simulator on the same topics, or with
     drivers:=false nothing (a bag or an outside simulator provides the topics). -->
<launch>
  <arg name="sim" default="false"/>
  <arg name="drivers" default="true"/>
  <arg name="rviz" default="false"/>
  <arg name="world" default="$(find laser_node)/config/worlds/thesis_dock.yaml"/>
  <arg name="left_port" default="/dev/ttyACM0"/>
  <arg name="right_port" default="/dev/ttyACM1"/>

  <group if="$(arg drivers)">
    <group if="$(arg sim)">
      <include file="$(find laser_node)/launch/simulator.launch">
        <arg name="world" value="$(arg world)"/>
        <arg name="rviz" value="$(arg rviz)"/>
      </include>
    </group>

    <group unless="$(arg sim)">
      <!-- Two URG-04LX with hokuyo_node, one namespace each: /laser_left/scan, /laser_right/scan. -->
      <group ns="laser_left">
        <node pkg="hokuyo_node" type="hokuyo_node" name="hokuyo_node" output="screen">
          <param name="port" value="$(arg left_port)"/>
          <param name="frame_id" value="laser_left"/>
          <param name="min_ang" value="-2.08621"/>
          <param name="max_ang" value="2.09235"/>
        </node>
      </group>
      <group ns="laser_right">
        <node pkg="hokuyo_node" type="hokuyo_node" name="hokuyo_node" output="screen">
          <param name="port" value="$(arg right_port)"/>
          <param name="frame_id" value="laser_right"/>
          <param name="min_ang" value="-2.08621"/>
          <param name="max_ang" value="2.09235"/>
        </node>
      </group>
      <!-- The TurtleBot 2 base: kobuki_node publishes /odom, obeys /mobile_base/commands/velocity. -->
      <include file="$(find turtlebot_bringup)/launch/minimal.launch"/>
      <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find laser_node)/launch/docking.rviz"/>
    </group>
  </group>
</launch>
