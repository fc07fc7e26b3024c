"""scan_combiner: both scans merged into one cloud in base_footprint, in real time.

Pairs the two scanners by time (message_filters), moves the right scan into
the left frame with transform.txt, the result to the robot centre with
~left_to_base, and drops the robot itself and everything beyond ~crop_radius.
When one scanner is late or silent the other one's scans are published alone
(said once, not every frame), so the aligner keeps seeing the dock.

Subscribed topics
  laser_left/scan, laser_right/scan (sensor_msgs/LaserScan)

Published topics
  combined_cloud (sensor_msgs/PointCloud2, base_footprint)  stamped with the newer scan's time;
      fields x y z (float32) and scanner (uint8: 0 laser_left, 1 laser_right), so that a
      consumer knows when a cloud comes from one scanner only

Parameters
  ~transform_file (str, ~/.ros/laser_node/transform.txt)  right -> left 4x4 from calibration
  ~left_to_base ([m, m, rad], [0.10, 0.10, 1.1781])  pose of laser_left in base_footprint
  ~crop_radius (m, 2.0, > 0)     points farther from the robot centre are dropped
  ~self_filter_radius (m, 0.2, >= 0 and < ~crop_radius)  points closer are the robot's own body
  ~pair_slop (s, 0.06, > 0)      the most two paired scans may differ in time
  ~single_timeout (s, 0.15, > 0) a scan waiting this long for its partner is published alone
A value outside its range refuses the node at start; an unknown private parameter is warned about.
A scan that cannot be used (laser_node.scan.check_scan: NaN/inf angles, ranges not matching the
angles) is dropped, said once per topic and fault every 10 s.
"""
import threading

import message_filters
import rospy
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Header

from laser_node import cloud, files
from laser_node.combiner import CombinerParams, ScanCombiner
from laser_node.params import Param, build, table
from laser_node.scan import check_scan, laser_scan_to_points
from laser_node_ros.common import DEFAULT_TRANSFORM_FILE, ThrottledLog, path_value, read_params, run_node

PARAMS = [
    Param('transform_file', DEFAULT_TRANSFORM_FILE, '', 'right -> left 4x4 from calibration'),
    Param('pair_slop', 0.06, 's', 'the most two paired scans may differ in time', low=0.0, low_open=True),
    Param('single_timeout', 0.15, 's', 'a scan waiting this long for its partner is published alone',
          low=0.0, low_open=True),
] + table(CombinerParams)


class ScanCombinerNode:
    def __init__(self):
        values = read_params(PARAMS)
        transform_file = path_value(values, 'transform_file')
        right_to_left = files.read_transform(transform_file)
        p = build(CombinerParams, values)
        self.combiner = ScanCombiner(right_to_left, p.left_to_base, crop_radius=p.crop_radius,
                                     self_filter_radius=p.self_filter_radius)
        self.single_timeout = values['single_timeout']
        self.pub = rospy.Publisher('combined_cloud', PointCloud2, queue_size=2)
        self.lock = threading.Lock()
        # Newest scan of each side not yet published, and whether that side is
        # currently reported as missing (to say so once).
        self.pending = {'left': None, 'right': None}
        self.missing = {'left': False, 'right': False}
        self.warn = ThrottledLog()
        self.last_stamp = None
        subs = {side: message_filters.Subscriber('laser_%s/scan' % side, LaserScan) for side in self.pending}
        self.topics = {side: sub.name for side, sub in subs.items()}
        for side, sub in subs.items():
            sub.registerCallback(self.on_scan, side)
        sync = message_filters.ApproximateTimeSynchronizer([subs['left'], subs['right']], queue_size=4,
                                                           slop=values['pair_slop'])
        sync.registerCallback(self.on_pair)
        rospy.Timer(rospy.Duration(0.02), self.flush_singles)
        rospy.loginfo('scan_combiner: transform %s, crop %.2f m', transform_file, self.combiner.crop_radius)

    def valid(self, scan, side):
        problem = check_scan(scan)
        if problem:
            self.warn(rospy.logwarn, (side, problem), 'scan_combiner: dropping a scan from %s: %s'
                      % (self.topics[side], problem))
            return False
        return True

    def on_scan(self, scan, side):
        with self.lock:
            if self.missing[side]:
                rospy.loginfo('scan_combiner: %s is back, combining both scanners again', self.topics[side])
                self.missing[side] = False
            self.pending[side] = (scan, rospy.get_time())

    def on_pair(self, left, right):
        with self.lock:
            for side, scan in (('left', left), ('right', right)):
                if self.pending[side] and self.pending[side][0] is scan:
                    self.pending[side] = None
        ok_left, ok_right = self.valid(left, 'left'), self.valid(right, 'right')
        self.publish(left if ok_left else None, right if ok_right else None)

    def flush_singles(self, _event):
        now = rospy.get_time()
        with self.lock:
            singles = {}
            for side, item in self.pending.items():
                if item is not None and now - item[1] > self.single_timeout:
                    singles[side] = item[0]
                    self.pending[side] = None
                    other = 'right' if side == 'left' else 'left'
                    if not self.missing[other]:
                        rospy.logwarn('scan_combiner: no scan from %s to pair with %s within %.2f s: '
                                      'publishing %s alone until it is back', self.topics[other],
                                      self.topics[side], self.single_timeout, self.topics[side])
                        self.missing[other] = True
        for side, scan in singles.items():
            if self.valid(scan, side):
                self.publish(scan if side == 'left' else None, scan if side == 'right' else None)

    def publish(self, left, right):
        scans = [s for s in (left, right) if s is not None]
        if not scans:
            return
        stamp = max(s.header.stamp for s in scans)
        with self.lock:
            # A single scan flushed after its pair was already published is old news.
            if self.last_stamp is not None and stamp <= self.last_stamp:
                return
            self.last_stamp = stamp
        points, scanner = self.combiner.combine_labelled(laser_scan_to_points(left) if left else None,
                                                         laser_scan_to_points(right) if right else None)
        try:
            self.pub.publish(cloud.points_to_cloud(points, Header(stamp=stamp, frame_id='base_footprint'),
                                                   scanner=scanner))
        except rospy.ROSException:
            pass  # only a closed topic: the flush timer outlived it at shutdown


def main():
    run_node('scan_combiner', ScanCombinerNode)
    rospy.spin()
