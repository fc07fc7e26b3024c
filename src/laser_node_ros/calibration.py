"""laser_calibration: ICP extrinsic calibration of the two scanners and the reference.

Stand the robot at the goal in front of the dock and run it. Each cycle
averages ``~scans_per_cycle`` time-paired scans per scanner, aligns the right
cloud onto the left one (from every initial guess and the previous cycle's
result; laser_node.calibration), logs the fit with its uncertainty and, when
the cycle is accepted, saves ``transform.txt`` and ``reference.pcd``
atomically, with the calibration report (YAML) next to them. A cycle is
refused, with the reason, when the result is implausible (free space, the
mounting), ambiguous (another alignment fits about as well) or uncertain
(1-sigma above ~max_sigma_xy / ~max_sigma_yaw, the weak direction named).

With ``~poses`` > 1, turn the robot in place a few degrees between static
batches (on command or by hand; keep it still for at least ~min_pose_scans
scans each time): one transform is fitted to every pose, the reference is
the first pose's (stand the robot at the goal first).

Subscribed topics
  laser_left/scan, laser_right/scan (sensor_msgs/LaserScan)  the two scanners

Published topics (latched)
  calibration/left_cloud (sensor_msgs/PointCloud2, laser_left)      left scanner, averaged
  calibration/right_cloud (sensor_msgs/PointCloud2, laser_left)     right scanner moved by the result
  calibration/combined_cloud (sensor_msgs/PointCloud2, base_footprint)  the reference

Parameters
  ~cycles (int, 0)               exit after this many cycles, saving every accepted one. 0: the default
                                 length: average until an accepted cycle's 1-sigma is at ~target_sigma_xy /
                                 ~target_sigma_yaw, save it once and exit; refuse (exit 1, saving nothing)
                                 after ~max_cycles, or earlier when the 1/sqrt(time) outlook cannot get
                                 there, or when ~target_patience cycles at the target were refused
                                 (laser_node.calibration.stopping_decision). With ~save_transform false,
                                 0 runs until shutdown. 1 is refused at start: a cycle is accepted only
                                 when it agrees with the one before it, so a calibration needs at least 2
  ~max_cycles (int, 120, >= 2)   the default length's limit (120 cycles of 100 pairs: 20 min)
  ~target_sigma_xy (m, 0.0002), ~target_sigma_yaw (rad, 0.0002: 0.0115 deg)  the default length's target
  ~target_patience (int, 3)      cycles at the target still refused that end the default length
  ~noise_correlation_lags (beams, 8)  residual correlation counted in the covariance
  ~scans_per_cycle (int, 100, >= 1)  scan pairs per cycle (10 s at 10 Hz); every cycle averages all scans
                                 since the robot last moved, so the result sharpens as 1/sqrt(time)
  ~save_transform (bool, true)   false: keep the existing transform file, take only a new reference
  ~transform_file (str, ~/.ros/laser_node/transform.txt)
  ~reference_file (str, ~/.ros/laser_node/reference.pcd)
  ~left_to_base ([m, m, rad], [0.10, 0.10, 1.1781])  pose of laser_left in base_footprint
  ~initial_yaw (rad, 3.92699)    ICP initial guess of the right -> left rotation (225 deg)
  ~reference_radius (m, 0.8)     the reference keeps points closer than this to the robot centre
  ~self_filter_radius (m, 0.2)   closer points are the robot itself
  ~calibration_radius (m, 1.5)   only points this close take part in the alignment
  ~max_rms (m, 0.01)             refuse a cycle whose overlap RMS is above this
  ~min_overlap_points (int, 60)  refuse when fewer right points have a left partner
  ~overlap_distance (m, 0.01)    distance that makes a right point overlap a left one
  ~min_dock_points (int, 100)    refuse when a scanner sees fewer points within reference_radius
  ~free_space_margin (m, 0.05), ~max_free_space_violations (share, 0.02)
                                 refuse when more points lie where the other scanner saw through
  ~max_cycle_change_xy (m, 0.003), ~max_cycle_change_yaw (rad, 0.007)
                                 a cycle is accepted only when it agrees this well with the previous one
  ~initial_translation ([m, m], [])  the guess' translation; [] = right scanner mirrors the left one
  ~initial_yaw_hypotheses ([rad], [0, -0.35, 0.35, -0.7, 0.7])  tried around initial_yaw on cycle 1
  ~scene_change (m, 0.003), ~scene_change_share (0.1)  a beam whose mean moved more than this and 3 sigma
                                 has moved; when more than this share of beams have, the robot moved and the
                                 average restarts (~poses > 1: a new pose)
  ~max_translation_offset (m, 0.1)  refuse a result that puts laser_right this far from the guess' place
  ~line_max_gap (m, 0.03), ~line_tolerance (m, 0.006), ~line_min_points (int, 8)
                                 the straight pieces of each averaged scan that the fine stage aligns onto
  ~fine_correspondence_distances ([m], [0.04, 0.02, 0.01])  the fine stage's windows, widest first
  ~fine_max_iterations (int, 30)  Gauss-Newton steps per window at most
  ~max_sigma_xy (m, 0.001)       refuse when the 1-sigma of the weakest translation direction is above
  ~max_sigma_yaw (rad, 0.000582)  refuse when the yaw's 1-sigma is above (0.0333 deg: 3 sigma = 0.1 deg)
  ~ambiguity_offset_xy (m, 0.015), ~ambiguity_offset_yaw (rad, 0.01)
                                 the winner is refined again from starts this far off ...
  ~ambiguity_cost_ratio (1.25), ~ambiguity_distance (m, 0.001)
                                 ... and a different minimum (farther than this and 3 sigma) whose cost is
                                 within this factor makes the cycle ambiguous: refused
  ~poses (int, 1)                static poses fitted together; 1 = the thesis' single pose
  ~min_pose_scans (int, 50)      a pose averaged over fewer scans is dropped when the robot moves on
  ~report_file (str, '': calibration_report.yaml next to ~transform_file; with ~save_transform false,
                                 <reference>_report.yaml)  the report of the saved calibration
                                 (a run that saves nothing writes calibration_report.refused.yaml beside it)
  ~pair_slop (s, 0.06)           scans further apart in time are not paired
  ~scan_timeout (s, 5.0)         a scanner silent this long is reported by topic name
  ~icp_coarse/... (point_to_line after point-to-point stages [0.2, 0.1] m, final 0.05 m, normal_radius 0.02 m):
                                 see config/calibration.yaml
Ranges: laser_node.calibration.CalibrationParams, laser_node.icp.IcpParams and PARAMS below; a value
outside refuses the node at start, an unknown private parameter is warned about. A scan that cannot
be used (laser_node.scan.check_scan) drops its pair, said once per topic and fault every 10 s.
"""
import math
import os
import sys
import threading
import time

import yaml

import message_filters
import rospy
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Header

from laser_node import cloud, files, geometry, icp
from laser_node.calibration import (Calibrator, CalibrationParams, CycleResult, report, report_text,
                                   stopping_decision, target_sigma)
from laser_node.params import Param, build, table
from laser_node.scan import check_scan
from laser_node_ros.common import (DEFAULT_REFERENCE_FILE, DEFAULT_TRANSFORM_FILE, ParameterError, ThrottledLog,
                                   icp_rows, icp_settings, path_value, read_params, run_node)


# The coarse ICP stage (see laser_node.calibration); ~icp_coarse/* override.
CALIBRATION_COARSE = {'metric': 'point_to_line', 'max_iterations': 100, 'transformation_epsilon': 1e-10,
                      'euclidean_fitness_epsilon': 1e-12, 'max_correspondence_distance': 0.05,
                      'coarse_distances': [0.2, 0.1], 'voxel_size': 0.0, 'normal_radius': 0.02}

PARAMS = ([
    # 1 cannot succeed: the first cycle is never accepted, it waits for a second one that agrees.
    Param('cycles', 0, '', 'exit after this many cycles (0: the default length, until the target 1-sigma); a '
          'cycle is accepted only when it agrees with the one before it, so 1 can never succeed',
          low=2, also=(0,)),
    Param('max_cycles', 120, '', 'the default length (~cycles 0) refuses after this many cycles without reaching '
          'the target 1-sigma', low=2),
    Param('scans_per_cycle', 100, '', 'scan pairs per cycle', low=1),
    Param('save_transform', True, '', 'false: keep the transform file, take only a new reference'),
    Param('transform_file', DEFAULT_TRANSFORM_FILE, '', 'the right -> left 4x4 written (or kept)'),
    Param('reference_file', DEFAULT_REFERENCE_FILE, '', 'the reference written'),
    Param('scan_timeout', 5.0, 's', 'a scanner silent this long is reported by topic name', low=0.0,
          low_open=True),
    Param('pair_slop', 0.06, 's', 'scans further apart in time are not paired', low=0.0, low_open=True),
    Param('report_file', '', '', "the report of the saved calibration; '': next to ~transform_file "
          '(with ~save_transform false, <reference>_report.yaml)'),
] + table(CalibrationParams) + icp_rows('icp_coarse/', CALIBRATION_COARSE))


class CalibrationNode:
    def __init__(self):
        values = read_params(PARAMS)
        self.params = build(CalibrationParams, values)
        self.cycles = values['cycles']
        self.max_cycles = values['max_cycles']
        self.scans_per_cycle = values['scans_per_cycle']
        self.save_transform = values['save_transform']
        self.transform_file = path_value(values, 'transform_file')
        self.reference_file = path_value(values, 'reference_file')
        self.scan_timeout = values['scan_timeout']
        pair_slop = values['pair_slop']
        # '' (config/calibration.yaml) = next to the transform file; a reference-only run (which keeps the
        # transform and its report) reports beside its reference.
        default_report = (os.path.join(os.path.dirname(self.transform_file), 'calibration_report.yaml')
                          if self.save_transform else os.path.splitext(self.reference_file)[0] + '_report.yaml')
        self.report_file = path_value(values, 'report_file') if values['report_file'] else default_report
        coarse = icp.IcpAligner(**icp_settings(values, 'icp_coarse/'))

        # Faults the operator can fix are reported before any aligning starts.
        outputs = [self.reference_file, self.report_file] + ([self.transform_file] if self.save_transform else [])
        for path in outputs:
            problem = files.check_writable(path)
            if problem:
                raise ParameterError('cannot write %s: %s; choose another path (~transform_file, '
                                     '~reference_file) or fix the permissions' % (path, problem))
        self.fixed_transform = None
        if not self.save_transform:
            self.fixed_transform = files.read_transform(self.transform_file)

        self.calibrator = Calibrator(self.params, coarse)
        self.saved_cycle = None
        self.wall_started = time.time()
        latched = dict(queue_size=1, latch=True)
        self.pub_left = rospy.Publisher('calibration/left_cloud', PointCloud2, **latched)
        self.pub_right = rospy.Publisher('calibration/right_cloud', PointCloud2, **latched)
        self.pub_combined = rospy.Publisher('calibration/combined_cloud', PointCloud2, **latched)

        self.lock = threading.Lock()
        self.pairs = []
        self.seen = {'left': 0, 'right': 0}
        self.saved = False
        self.done = threading.Event()
        self.exit_reason = None
        self.warn = ThrottledLog()
        left = message_filters.Subscriber('laser_left/scan', LaserScan)
        right = message_filters.Subscriber('laser_right/scan', LaserScan)
        self.left_topic, self.right_topic = left.name, right.name
        left.registerCallback(lambda m: self._count('left'))
        right.registerCallback(lambda m: self._count('right'))
        sync = message_filters.ApproximateTimeSynchronizer([left, right], queue_size=10, slop=pair_slop)
        sync.registerCallback(self.on_pair)
        self.started = rospy.get_time()
        rospy.Timer(rospy.Duration(1.0), self.check_silence)
        mode = 'reference only (transform kept from %s)' % self.transform_file if not self.save_transform \
            else 'transform and reference'
        rospy.loginfo('laser_calibration: %s; %s cycles of %d scan pairs; writing %s',
                      mode, self.cycles or ('until the target 1-sigma, at most %d' % self.max_cycles
                                            if self.fixed_transform is None else 'unlimited'), self.scans_per_cycle,
                      ', '.join(outputs))

    def _count(self, which):
        self.seen[which] += 1

    def check_silence(self, _event):
        waited = rospy.get_time() - self.started
        if waited < self.scan_timeout:
            return
        silent = [topic for which, topic in (('left', self.left_topic), ('right', self.right_topic))
                  if self.seen[which] == 0]
        if silent and not self.done.is_set():
            self.finish('no scan received on %s for %.0f s: is the scanner connected and its driver '
                        'running (or the topic remapped)?' % (' and '.join(silent), waited))

    def on_pair(self, left, right):
        for scan, topic in ((left, self.left_topic), (right, self.right_topic)):
            problem = check_scan(scan)
            if problem:
                self.warn(rospy.logwarn, (topic, problem), 'laser_calibration: dropping a scan pair, the scan '
                          'from %s cannot be used: %s' % (topic, problem))
                return
        with self.lock:
            if self.done.is_set():
                return
            self.pairs.append((left, right))
            if len(self.pairs) < self.scans_per_cycle:
                return
            pairs, self.pairs = self.pairs, []
        try:
            self.run_cycle(pairs)
        except Exception as exc:  # a fault in one cycle must not leave a half-done calibration
            self.finish('calibration cycle failed: %s' % exc)

    def run_cycle(self, pairs):
        if self.calibrator.add_scans([p[0] for p in pairs], [p[1] for p in pairs]):
            rospy.logwarn('laser_calibration: the scene changed (robot moved?): averaging starts again')
        left_points, right_points = self.calibrator.left.points(), self.calibrator.right.points()
        if self.fixed_transform is not None:
            result = self.reference_only_cycle(left_points, right_points)
        else:
            result = self.calibrator.cycle()
        log = rospy.loginfo if result.accepted else rospy.logwarn
        log('laser_calibration: %s', result.describe())
        self.publish(left_points, right_points, result)
        if self.cycles or self.fixed_transform is not None:
            # A fixed count (or a new reference only): every accepted cycle is saved, the last one stays.
            if result.accepted:
                self.save(result)
            if self.cycles and len(self.calibrator.history) >= self.cycles:
                self.finish(None if self.saved else 'no cycle was accepted; last: %s' % result.reason)
            return
        # The default length: until the uncertainty is good enough, then save once; or refuse, saying why.
        history = self.calibrator.history
        decision, reason = stopping_decision(history, len(history), self.max_cycles, self.scans_per_cycle,
                                             self.params)
        if decision == 'save':
            self.save(result)
            self.finish(None)
        elif decision == 'refuse':
            self.finish(reason)
        elif result.accepted:
            xy, yaw = target_sigma(self.params)
            rospy.loginfo('laser_calibration: accepted but not yet at the target 1-sigma (%.2f mm, %.4f deg): '
                          'averaging on (~max_cycles %d)', xy * 1e3, math.degrees(yaw), self.max_cycles)

    def reference_only_cycle(self, left_points, right_points):
        moved = geometry.transform_points(self.fixed_transform, right_points)
        reference = self.calibrator.reference(left_points, moved)
        number = len(self.calibrator.history) + 1
        enough = len(reference) >= self.params.min_dock_points
        result = CycleResult(number, self.fixed_transform, math.nan, math.nan, 0, math.nan,
                             self.calibrator.left.scans, None, None, enough,
                             'ok' if enough else 'only %d reference points within %.2f m (need %d): is the '
                             'robot in front of the dock?' % (len(reference), self.params.reference_radius,
                                                              self.params.min_dock_points),
                             reference if enough else None)
        self.calibrator.history.append(result)
        return result

    def publish(self, left_points, right_points, result):
        stamp = rospy.Time.now()
        self.pub_left.publish(cloud.points_to_cloud(left_points, Header(stamp=stamp, frame_id='laser_left')))
        moved = geometry.transform_points(result.right_to_left, right_points)
        self.pub_right.publish(cloud.points_to_cloud(moved, Header(stamp=stamp, frame_id='laser_left')))
        if result.reference is not None:
            self.pub_combined.publish(cloud.points_to_cloud(
                result.reference, Header(stamp=stamp, frame_id='base_footprint')))

    def save(self, result):
        # Reference first: a transform without its matching reference is worse than the old pair.
        icp.write_pcd(self.reference_file, result.reference)
        if self.fixed_transform is None:
            files.write_transform(self.transform_file, result.right_to_left)
        self.saved = True
        self.saved_cycle = result
        self.write_report(self.report_file)
        rospy.loginfo('laser_calibration: saved %s%s and %s (%d reference points)', self.reference_file,
                      '' if self.fixed_transform is not None else ', ' + self.transform_file, self.report_file,
                      len(result.reference))

    def report(self):
        return report(self.calibrator.history, self.params, self.wall_started, time.time(),
                      self.transform_file if self.fixed_transform is None else None, self.reference_file,
                      self.saved_cycle, None if self.saved else self.exit_reason)

    def write_report(self, path):
        data = self.report()

        def write(tmp):
            with open(tmp, 'w') as f:
                f.write('# laser_calibration report (laser_node): units in the keys; see README "Calibration report"\n')
                yaml.safe_dump(data, f, default_flow_style=None, sort_keys=False, width=120)
        files.atomic_write(path, write)
        return data

    def finish(self, error):
        if self.done.is_set():
            return
        self.exit_reason = error
        self.done.set()
        try:
            # A run that saved nothing must not overwrite the report of the files it kept.
            root, ext = os.path.splitext(self.report_file)
            data = self.write_report(self.report_file if self.saved else root + '.refused' + ext)
            rospy.loginfo('laser_calibration report:\n%s', report_text(data))
        except (OSError, ValueError) as exc:
            rospy.logerr('laser_calibration: could not write the report: %s', exc)
        if error:
            rospy.logerr('laser_calibration: %s%s', error,
                         '' if not self.saved else ' (an earlier accepted cycle was saved)')
        rospy.signal_shutdown('calibration finished')


def main():
    node = run_node('laser_calibration', CalibrationNode)
    rospy.spin()
    # The contract: 0 when a calibration was saved, non-zero (with the reason logged) otherwise.
    sys.exit(0 if node.saved else 1)
