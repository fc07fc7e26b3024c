<?xml version="1.0"?>
<!-- One URG-04LX scanner (drivers.launch includes it once per side): its driver in the
     namespace laser_<side>, publishing laser_<side>/scan in the frame laser_<side>, as the
     contract names them. hokuyo_node and urg_node name the same settings differently. -->
<launch>
  <arg name="side" default="left"/>               <!-- left or right: the namespace and the frame -->
  <arg name="port" default="/dev/ttyACM0"/>       <!-- the scanner's serial device -->
  <arg name="driver" default="hokuyo_node"/>      <!-- hokuyo_node or urg_node (drivers.launch checks it) -->
  <!-- [rad] the URG-04LX's whole field of view (240 deg), as the simulator publishes it -->
  <arg name="angle_min" default="-2.08621"/>
  <arg name="angle_max" default="2.09235"/>

  <!-- A driver that is not installed stops the launch naming it ("Resource not found: urg_node")
       instead of starting everything else without this scanner. -->
  <arg name="driver_path" value="$(eval find(driver))"/>

  <group ns="laser_$(arg side)">
    <node if="$(eval driver == 'hokuyo_node')" pkg="hokuyo_node" type="hokuyo_node" name="hokuyo_node"
          output="screen">
      <param name="port" value="$(arg port)"/>
      <param name="frame_id" value="laser_$(arg side)"/>
      <param name="min_ang" value="$(arg angle_min)"/>
      <param name="max_ang" value="$(arg angle_max)"/>
    </node>
    <!-- urg_node publishes `scan` in its namespace too; its own default frame is `laser`. -->
    <node if="$(eval driver == 'urg_node')" pkg="urg_node" type="urg_node" name="urg_node" output="screen">
      <param name="serial_port" value="$(arg port)"/>
      <param name="frame_id" value="laser_$(arg side)"/>
      <param name="angle_min" value="$(arg angle_min)"/>
      <param name="angle_max" value="$(arg angle_max)"/>
    </node>
  </group>
</launch>
