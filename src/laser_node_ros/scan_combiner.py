"""scan_combiner: both scans merged into one cloud in base_footprint, in real time.

Pairs the two scanners by time (laser_node.pairing: the nearest partner
within ~pair_slop), moves the right scan into the left frame with
transform.txt, the result to the robot centre with ~left_to_base (with
~use_tf: laser_left's mounting read once from TF, where the robot's URDF
publishes it; the node does not start without it), and drops
the robot itself and everything beyond ~crop_radius. When one scanner is
late or silent the other one's scans are published alone (said once, not
every frame), so the aligner keeps seeing the dock.

Subscribed topics
  laser_left/scan, laser_right/scan (sensor_msgs/LaserScan)

Published topics
  combined_cloud (sensor_msgs/PointCloud2, base_footprint)  stamped with the newer scan's time;
      fields x y z (float32) and scanner (uint8: 0 laser_left, 1 laser_right), so that a
      consumer knows when a cloud comes from one scanner only

Diagnostics (/diagnostics, laser_node_ros.health): each scanner's rate and silence, the pairing offset.

Parameters (laser_node.pipeline.SCAN_COMBINER; config/scan_combiner.yaml)
%s
A value outside its range refuses the node at start; an unknown private parameter is warned about.
A scan that cannot be used (laser_node.scan.check_scan: NaN/inf angles, ranges not matching the
angles) is dropped, said once per topic and fault every 10 s.
"""
import threading

import rospy
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Header

from laser_node import cloud, files, pipeline
from laser_node.scan import laser_scan_to_points
from laser_node_ros.common import ThrottledLog, left_mounting, path_value, read_params, run_node
from laser_node_ros.health import ScanCombinerHealth

__doc__ %= pipeline.parameter_doc(pipeline.SCAN_COMBINER)


class ScanCombinerNode:
    def __init__(self):
        values = read_params(pipeline.SCAN_COMBINER)
        transform_file = path_value(values, 'transform_file')
        right_to_left = files.read_transform(transform_file)  # a missing file is said before any wait on TF
        left_mounting(values)
        self.combiner = pipeline.make_combiner(values, right_to_left)
        self.pairing = pipeline.make_pairing(values)
        self.pub = rospy.Publisher('combined_cloud', PointCloud2, queue_size=2)
        self.lock = threading.Lock()
        self.warn = ThrottledLog()
        self.health = ScanCombinerHealth(values)
        self.topics = {}
        for side in ('left', 'right'):
            sub = rospy.Subscriber('laser_%s/scan' % side, LaserScan, self.on_scan, side, queue_size=4)
            self.topics[side] = sub.resolved_name
        rospy.Timer(rospy.Duration(0.02), self.flush_singles)
        rospy.loginfo('scan_combiner: transform %s, crop %.2f m', transform_file, self.combiner.crop_radius)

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
                rospy.loginfo('scan_combiner: %s is back, combining both scanners again', self.topics[notice[1]])
            elif notice[0] == 'missing':
                missing, alone = self.topics[notice[1]], self.topics[notice[2]]
                rospy.logwarn('scan_combiner: no scan from %s to pair with %s within %.2f s: publishing %s alone '
                              'until it is back', missing, alone, self.pairing.single_timeout, alone)
            else:
                side, problem = notice[1], notice[2]
                self.warn(rospy.logwarn, (side, problem), 'scan_combiner: dropping a scan from %s: %s'
                          % (self.topics[side], problem))

    def publish(self, released):
        for r in released:
            self.health.on_release(r)
            stamp = max(s.header.stamp for s in (r.left, r.right) if s is not None)
            points, scanner = self.combiner.combine_labelled(
                laser_scan_to_points(r.left) if r.left is not None else None,
                laser_scan_to_points(r.right) if r.right is not None else None)
            try:
                self.pub.publish(cloud.points_to_cloud(points, Header(stamp=stamp, frame_id='base_footprint'),
                                                       scanner=scanner))
            except rospy.ROSException:
                pass  # only a closed topic: the flush timer outlived it at shutdown


def main():
    run_node('scan_combiner', ScanCombinerNode)
    rospy.spin()
