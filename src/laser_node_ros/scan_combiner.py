"""scan_combiner: the scanners' scans merged into one cloud in base_footprint, in real time.

Groups the scanners by time (laser_node.pairing: the nearest partner of each
within ~pair_slop). With ~scanners [] (the TurtleBot's two): moves the right
scan into the left frame with transform.txt, the result to the robot centre
with ~left_to_base (with ~use_tf: laser_left's mounting read once from TF,
where the robot's URDF publishes it; the node does not start without it).
With ~scanners listing N scanners: each by its mounting in base_footprint
(from ~mountings_file where it names the scanner). Then drops the robot
itself and everything beyond ~crop_radius. When a scanner is late or silent
the others' scans are published without it (said once, not every frame),
so the aligner keeps seeing the dock.

With ~motion_compensation every beam (its scan's stamp plus its index times
time_increment) is moved with odometry to the robot's pose at the cloud's
stamp; without odometry covering the scans (none yet, or stale) the cloud
is merged as it is, warned every 10 s.

Subscribed topics
  laser_left/scan, laser_right/scan (sensor_msgs/LaserScan), or each ~scanners entry's topic
  odom (nav_msgs/Odometry)  only with ~motion_compensation

Published topics
  combined_cloud (sensor_msgs/PointCloud2, base_footprint)  stamped with the newest scan's time (the
      time it describes, with ~motion_compensation); fields x y z (float32) and scanner (uint8: 0
      laser_left, 1 laser_right; with ~scanners the index in the list), so that a consumer knows
      when a cloud lacks a scanner

Diagnostics (/diagnostics, laser_node_ros.health): each scanner's rate and silence, the pairing offset.

Parameters (laser_node.pipeline.SCAN_COMBINER; config/scan_combiner.yaml)
%s
A value outside its range refuses the node at start; an unknown private parameter is warned about.
A scan that cannot be used (laser_node.scan.check_scan: NaN/inf angles, ranges not matching the
angles) is dropped, said once per topic and fault every 10 s.
"""
import threading

import rospy
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Header

from laser_node import cloud, files, pipeline
from laser_node.geometry import quaternion_yaw
from laser_node_ros.common import ThrottledLog, left_mounting, path_value, read_params, run_node
from laser_node_ros.health import ScanCombinerHealth

__doc__ %= pipeline.parameter_doc(pipeline.SCAN_COMBINER)


class ScanCombinerNode:
    def __init__(self):
        values = read_params(pipeline.SCAN_COMBINER)
        if values['scanners']:
            topics = {entry['name']: entry['topic'] for entry in values['scanners']}
            self.combiner = pipeline.make_combiner(values)
            source = 'scanners %s' % ', '.join(topics)
            if values['use_tf']:
                rospy.logwarn('scan_combiner: ~use_tf reads laser_left of the two-scanner contract; with ~scanners '
                              'the mountings are the list\'s and ~mountings_file\'s, TF is not read')
        else:
            topics = {side: 'laser_%s/scan' % side for side in ('left', 'right')}
            transform_file = path_value(values, 'transform_file')
            right_to_left = files.read_transform(transform_file)  # a missing file is said before any wait on TF
            left_mounting(values)
            self.combiner = pipeline.make_combiner(values, right_to_left)
            source = 'transform %s' % transform_file
        self.pairing = pipeline.make_pairing(values)
        self.compensation = pipeline.make_motion_compensation(values)
        self.pub = rospy.Publisher('combined_cloud', PointCloud2, queue_size=2)
        self.lock = threading.Lock()
        self.warn = ThrottledLog()
        self.health = ScanCombinerHealth(values, topics)
        self.topics = {}
        for key, topic in topics.items():
            sub = rospy.Subscriber(topic, LaserScan, self.on_scan, key, queue_size=4)
            self.topics[key] = sub.resolved_name
        if self.compensation is not None:
            self.odom_topic = rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=20).resolved_name
        rospy.Timer(rospy.Duration(0.02), self.flush_singles)
        rospy.loginfo('scan_combiner: %s, crop %.2f m, motion compensation %s', source, self.combiner.crop_radius,
                      'on' if self.compensation is not None else 'off')

    def on_odom(self, msg):
        pose = msg.pose.pose
        with self.lock:
            self.compensation.add(msg.header.stamp.to_sec(),
                                  (pose.position.x, pose.position.y, quaternion_yaw(pose.orientation)))

    def on_scan(self, scan, side):
        self.health.on_scan(side, scan)
        with self.lock:
            released = self.pairing.add(side, scan, scan.header.stamp.to_sec(), rospy.get_time())
            self.say(self.pairing.take_notices())
        self.publish(released)

    def flush_singles(self, _event):
        with self.lock:
            released = self.pairing.flush(rospy.get_time())
            self.say(self.pairing.take_notices())
        self.publish(released)

    def say(self, notices):
        for notice in notices:
            if notice[0] == 'back':
                rospy.loginfo('scan_combiner: %s is back, combining all scanners again', self.topics[notice[1]])
            elif notice[0] == 'missing':
                missing, alone = self.topics[notice[1]], self.topics[notice[2]]
                if len(self.topics) == 2:
                    rospy.logwarn('scan_combiner: no scan from %s to pair with %s within %.2f s: publishing %s alone '
                                  'until it is back', missing, alone, self.pairing.single_timeout, alone)
                else:
                    rospy.logwarn('scan_combiner: no scan from %s to group with %s within %.2f s: publishing the '
                                  'others without it until it is back', missing, alone, self.pairing.single_timeout)
            else:
                side, problem = notice[1], notice[2]
                self.warn(rospy.logwarn, (side, problem), 'scan_combiner: dropping a scan from %s: %s'
                          % (self.topics[side], problem))

    def publish(self, released):
        for r in released:
            self.health.on_release(r)
            stamp = max(s.header.stamp for s in r.scans if s is not None)
            with self.lock:   # the odometry history is the odom callback's too
                points, scanner, compensated = self.combiner.combine_scans(r.scans, self.compensation)
            if self.compensation is not None and not compensated:
                self.warn(rospy.logwarn, 'uncompensated', 'scan_combiner: no odometry on %s covering the scans of '
                          '%.3f s: merging them without motion compensation' % (self.odom_topic, stamp.to_sec()))
            try:
                self.pub.publish(cloud.points_to_cloud(points, Header(stamp=stamp, frame_id='base_footprint'),
                                                       scanner=scanner))
            except rospy.ROSException:
                pass  # only a closed topic: the flush timer outlived it at shutdown


def main():
    run_node('scan_combiner', ScanCombinerNode)
    rospy.spin()
