<?xml version="1.0"?>
<!-- One scanner of the industrial robot (industrial.launch.xml includes it once per scanner of
     config/scan_combiner_industrial.yaml): its driver in the namespace <name>, publishing <name>/scan in
     the frame <name>, the names the scan_combiner's ~scanners list takes by default (interface.md
     "Industrial robot"). Each driver reads its settings under its own names (from its source):
     cob_sick_s300 (SICK S300 over RS-422): port, frame_id, in its namespace (not private); publishes `scan`.
     sick_safetyscanners (microScan3 / nanoScan3 / outdoorScan3, Ethernet): ~sensor_ip, ~host_ip, ~frame_id;
       publishes `scan` in its namespace.
     sick_scan_xd (sick_generic_caller; the TiM7xxS safety scanner and SICK's other LiDARs, Ethernet):
       ~scanner_type, ~hostname, ~frame_id, ~laserscan_topic (given whole: /<name>/scan); its own TF off.
     urg_node (Hokuyo UST-10LX, Ethernet): ~ip_address, ~frame_id; publishes `scan` in its namespace. -->
<launch>
  <arg name="name" default="laser_front_left"/>   <!-- the scanner: its namespace and its frame -->
  <arg name="driver" default="cob_sick_s300"/>    <!-- industrial.launch.xml checks it -->
  <arg name="port" default="/dev/ttyUSB0"/>       <!-- cob_sick_s300: the scanner's serial device -->
  <arg name="ip" default="192.168.1.11"/>         <!-- the Ethernet drivers: the scanner's IPv4 address -->
  <arg name="host_ip" default="192.168.1.9"/>     <!-- sick_safetyscanners: this computer's address the scanner sends to -->
  <arg name="sick_scan_type" default="sick_tim_7xxS"/>  <!-- sick_scan_xd: its ~scanner_type -->
  <!-- a YAML of the driver's other settings (e.g. cob_sick_s300's scan_id, inverted, fields), loaded where the
       driver reads them; the name, device and frame above win over it; '': none -->
  <arg name="scanner_params" default=""/>

  <!-- A driver that is not installed stops the launch naming it ("Resource not found: sick_safetyscanners")
       instead of starting everything else without this scanner. -->
  <arg name="driver_path" value="$(eval find(driver))"/>
  <arg name="load_params" value="$(eval scanner_params != '')"/>

  <group ns="$(arg name)">
    <group if="$(eval driver == 'cob_sick_s300')">
      <rosparam if="$(arg load_params)" command="load" file="$(arg scanner_params)"/>
      <param name="port" value="$(arg port)"/>
      <param name="frame_id" value="$(arg name)"/>
      <node pkg="cob_sick_s300" type="cob_sick_s300" name="cob_sick_s300" output="screen"/>
    </group>
    <node if="$(eval driver == 'sick_safetyscanners')" pkg="sick_safetyscanners" type="sick_safetyscanners_node"
          name="sick_safetyscanners" output="screen">
      <rosparam if="$(arg load_params)" command="load" file="$(arg scanner_params)"/>
      <param name="sensor_ip" value="$(arg ip)"/>
      <param name="host_ip" value="$(arg host_ip)"/>
      <param name="frame_id" value="$(arg name)"/>
    </node>
    <node if="$(eval driver == 'sick_scan_xd')" pkg="sick_scan_xd" type="sick_generic_caller" name="sick_scan_xd"
          output="screen">
      <rosparam if="$(arg load_params)" command="load" file="$(arg scanner_params)"/>
      <param name="scanner_type" value="$(arg sick_scan_type)"/>
      <param name="nodename" value="$(arg name)"/>
      <param name="hostname" value="$(arg ip)"/>
      <param name="frame_id" value="$(arg name)"/>
      <param name="laserscan_topic" value="/$(arg name)/scan"/>
      <!-- [Hz] 0: no TF from the driver (it would publish map -> the scanner); the mountings are the robot's -->
      <param name="tf_publish_rate" value="0.0"/>
    </node>
    <node if="$(eval driver == 'urg_node')" pkg="urg_node" type="urg_node" name="urg_node" output="screen">
      <rosparam if="$(arg load_params)" command="load" file="$(arg scanner_params)"/>
      <param name="ip_address" value="$(arg ip)"/>
      <param name="frame_id" value="$(arg name)"/>
    </node>
  </group>
</launch>
