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

N scanners (~scanners, the industrial robot: calibration.launch robot:=industrial loads
config/calibration_industrial.yaml): every listed scanner's mounting in base_footprint is calibrated at
once from their overlaps (JointCalibrationNode, laser_node.calibration.joint; the first scanner is held
at its measured pose), judged by the same checks scanner by scanner and by the loop closure; an
accepted calibration writes the reference (every scanner), ``~mountings_file`` (mountings.yaml) and
the calibration report beside it (``<mountings>_report.yaml``, or ``~report_file``; per scanner its
mounting, 1-sigma and the checks' figures, the loop closure), each atomically, a refused one only
``<report>.refused.yaml``; ~cycles and the exit statuses as below. ``~scanners`` [] (the
default) is the two-scanner calibration described here.

The mounting on TF: with ``~use_tf`` laser_left's mounting is read once at
start from TF (base_footprint -> laser_left, the robot's URDF through
robot_state_publisher) instead of ``~left_to_base``. A saved transform is
also written as laser_right's mounting in base_footprint, beside the
transform file: ``<transform>_laser_right_joint.urdf`` (a URDF joint) and
``<transform>_laser_right_static_tf.txt`` (a static_transform_publisher line
and launch node), to paste into the robot's description; the report names
them. With ``~publish_tf`` the saved mounting is published on /tf_static too
(off by default: a URDF that has the joint publishes it already).

Subscribed topics
  laser_left/scan, laser_right/scan (sensor_msgs/LaserScan)  the two scanners

Published topics (latched)
  calibration/left_cloud (sensor_msgs/PointCloud2, laser_left)      left scanner, averaged
  calibration/right_cloud (sensor_msgs/PointCloud2, laser_left)     right scanner moved by the result
  calibration/combined_cloud (sensor_msgs/PointCloud2, base_footprint)  the reference
  /tf_static (tf2_msgs/TFMessage)  with ~publish_tf: base_footprint -> laser_right (and -> laser_left
      unless ~use_tf), from the saved calibration
  laser_calibration/progress (laser_node/CalibrationProgress, the node's own)  after every cycle: cycle, scan pairs, the 1-sigma (xy [m], yaw
      [rad]) against the target, seconds elapsed and the forecast left (NaN: unknown), mode, state
      (averaging, saved, refused); the same as one log line

With ~cycles 0 (the default length) it averages until an accepted cycle's 1-sigma is at the
target of ~mode (laser_node.calibration.MODES) or ~target_sigma_xy / ~target_sigma_yaw, saves it
once and exits. ~mode docking (the default) is what docking needs: the reference and the live cloud
share the transform, so its error cancels at the goal (bench/results_calibration_need.md); 20 s
of scanning at the thesis' dock, longer where the dock's geometry is weaker. ~mode survey is for
a mounting kept for good (ten calibrations in a row within 1 mm / 0.05 deg): 10-17 min there; it refuses (exit 1, saving nothing)
after ~max_cycles, earlier when the 1/sqrt(time) outlook cannot get there, or when ~target_patience
cycles at the target were refused (laser_node.calibration.stopping). With ~save_transform
false, 0 runs until shutdown.

Parameters (laser_node.pipeline.CALIBRATION; config/calibration.yaml; ~icp_coarse/... is the coarse
ICP stage before the calibration's own fine stage)
%s
A value outside its range refuses the node at start, an unknown private parameter is warned about.
Scans are paired by time as the combiner and Teach pair them (laser_node.pairing.ScanPairing, ~pair_slop),
pairs only. A scan that cannot be used (laser_node.scan.check_scan) drops its pair, said once per topic and
fault every 10 s.
"""
import math
import os
import sys
import threading
import time

import rospy
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Header

from laser_node import cloud, files, geometry, icp, mounting, pipeline
from laser_node.calibration import (CycleResult, joint_report, progress, report, report_text, stopping_decision,
                                   target_sigma, write_report)
from laser_node.msg import CalibrationProgress
from laser_node.scan import check_scan
from laser_node_ros.common import ParameterError, ThrottledLog, left_mounting, path_value, read_params, run_node


__doc__ %= pipeline.parameter_doc(pipeline.CALIBRATION)


def run_guarded(node, scans):
    """node.run_cycle(scans), one cycle at a time, whichever scanner's callback completed the batch."""
    with node.cycle_lock:
        try:
            node.run_cycle(scans)
        except Exception as exc:  # a fault in one cycle must not leave a half-done calibration
            node.finish('calibration cycle failed: %s' % exc)


def end_by_default_length(node, result):
    """The default length (~cycles 0) after `result`: until the uncertainty is good enough, then save once and
    finish; or refuse, saying why. Returns the decision ('save', 'refuse', 'continue')."""
    history = node.calibrator.history
    decision, reason = stopping_decision(history, len(history), node.max_cycles, node.scans_per_cycle, node.params)
    if decision == 'save':
        node.save(result)
    report_progress(node, result, decision)
    if decision != 'continue':
        node.finish(None if decision == 'save' else reason)
    return decision


def progress_publisher():
    """~progress: latched, so that a tool started late still sees where the calibration stands."""
    return rospy.Publisher('~progress', CalibrationProgress, queue_size=10, latch=True)


def report_progress(node, result, decision):
    """The progress after a cycle (laser_node.calibration.progress): one log line and ~progress."""
    now = rospy.get_time()
    state = progress(result, len(node.calibrator.history), node.scans_per_cycle, now - node.started,
                     node.params, decision, node.cycles)
    rospy.loginfo('laser_calibration: %s', state.describe())
    node.pub_progress.publish(CalibrationProgress(
        stamp=rospy.Time.from_sec(now), mode=state.mode, state=state.state, cycle=state.cycle, scans=state.scans,
        sigma_xy=state.sigma_xy, sigma_yaw=state.sigma_yaw, target_xy=state.target_xy,
        target_yaw=state.target_yaw, seconds_elapsed=state.seconds_elapsed, seconds_left=state.seconds_left))


class CalibrationNode:
    def __init__(self, values):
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

        # Faults the operator can fix are reported before any aligning starts.
        outputs = [self.reference_file, self.report_file] + (
            [self.transform_file] + list(mounting.mounting_files(self.transform_file)) if self.save_transform else [])
        for path in outputs:
            problem = files.check_writable(path)
            if problem:
                raise ParameterError('cannot write %s: %s; choose another path (~transform_file, '
                                     '~reference_file) or fix the permissions' % (path, problem))
        self.fixed_transform = None
        if not self.save_transform:
            self.fixed_transform = files.read_transform(self.transform_file)
        self.use_tf = values['use_tf']
        self.left_to_base_matrix = left_mounting(values)  # ~use_tf: values['left_to_base'] from TF
        self.saved_mounting = None  # what save() wrote and published of laser_right's mounting, for the report
        self.tf_broadcaster = None
        if values['publish_tf']:
            import tf2_ros
            self.tf_broadcaster = tf2_ros.StaticTransformBroadcaster()

        self.calibrator = pipeline.make_calibrator(values)
        self.params = self.calibrator.params
        self.saved_cycle = None
        self.wall_started = time.time()
        latched = dict(queue_size=1, latch=True)
        self.pub_left = rospy.Publisher('calibration/left_cloud', PointCloud2, **latched)
        self.pub_right = rospy.Publisher('calibration/right_cloud', PointCloud2, **latched)
        self.pub_combined = rospy.Publisher('calibration/combined_cloud', PointCloud2, **latched)
        self.pub_progress = progress_publisher()

        self.lock = threading.Lock()
        self.pairs = []
        self.seen = {'left': 0, 'right': 0}
        self.saved = False
        self.done = threading.Event()
        self.exit_reason = None
        self.warn = ThrottledLog()
        # Pairs only (the average wants both scanners at once): a scan alone never goes.
        self.pairing = pipeline.make_pairing({'pair_slop': pair_slop, 'single_timeout': math.inf})
        self.cycle_lock = threading.Lock()  # one cycle at a time, whichever scanner's callback completes it
        subscribers = {side: rospy.Subscriber('laser_%s/scan' % side, LaserScan, self.on_scan, side)
                       for side in ('left', 'right')}
        self.topics = {side: sub.resolved_name for side, sub in subscribers.items()}
        self.started = rospy.get_time()
        rospy.Timer(rospy.Duration(1.0), self.check_silence)
        mode = 'reference only (transform kept from %s)' % self.transform_file if not self.save_transform \
            else 'transform and reference'
        xy, yaw = target_sigma(self.params)
        rospy.loginfo('laser_calibration: %s; %s cycles of %d scan pairs; writing %s',
                      mode, self.cycles or ('until the target 1-sigma (%s mode: %.2f mm / %.4f deg), at most %d'
                                            % (self.params.mode, xy * 1e3, math.degrees(yaw), self.max_cycles)
                                            if self.fixed_transform is None else 'unlimited'), self.scans_per_cycle,
                      ', '.join(outputs))

    def check_silence(self, _event):
        waited = rospy.get_time() - self.started
        if waited < self.scan_timeout:
            return
        silent = [self.topics[side] for side in ('left', 'right') if self.seen[side] == 0]
        if silent and not self.done.is_set():
            self.finish('no scan received on %s for %.0f s: is the scanner connected and its driver '
                        'running (or the topic remapped)?' % (' and '.join(silent), waited))

    def on_scan(self, scan, side):
        """A scan of `side`: paired (laser_node.pairing.ScanPairing); a cycle runs once scans_per_cycle pairs are in.

        A pair one of whose scans the checks refuse (laser_node.scan.check_scan) is dropped whole.
        """
        with self.lock:
            self.seen[side] += 1
            released = self.pairing.add(side, scan, scan.header.stamp.to_sec(), rospy.get_time())
            for notice in self.pairing.take_notices():
                if notice[0] == 'refused':
                    topic, problem = self.topics[notice[1]], notice[2]
                    self.warn(rospy.logwarn, (topic, problem), 'laser_calibration: dropping a scan pair, the scan '
                              'from %s cannot be used: %s' % (topic, problem))
            if self.done.is_set():
                return
            self.pairs += [(r.left, r.right) for r in released if r.left is not None and r.right is not None]
            if len(self.pairs) < self.scans_per_cycle:
                return
            pairs, self.pairs = self.pairs, []
        run_guarded(self, pairs)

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
            done = self.cycles and len(self.calibrator.history) >= self.cycles
            report_progress(self, result, ('save' if self.saved else 'refuse') if done else 'continue')
            if done:
                self.finish(None if self.saved else 'no cycle was accepted; last: %s' % result.reason)
            return
        if end_by_default_length(self, result) == 'continue' and result.accepted:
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
        self.save_mounting(result.right_to_left)
        self.saved = True
        self.saved_cycle = result
        self.write_report(self.report_file)
        rospy.loginfo('laser_calibration: saved %s%s and %s (%d reference points)', self.reference_file,
                      '' if self.fixed_transform is not None else ', ' + self.transform_file, self.report_file,
                      len(result.reference))
        if 'urdf_file' in self.saved_mounting:
            rospy.loginfo('laser_calibration: laser_right\'s mounting for the robot\'s description: %s, %s%s',
                          self.saved_mounting['urdf_file'], self.saved_mounting['static_transform_publisher_file'],
                          ' (and on /tf_static)' if self.saved_mounting['published_on_tf_static'] else '')

    def save_mounting(self, right_to_left):
        """laser_right in base_footprint: as URDF and TF snippets with a new transform, on /tf_static if asked."""
        right = mounting.right_mounting(self.left_to_base_matrix, right_to_left)
        xyz, rpy = [float(v) for v in right[:3, 3]], [float(v) for v in mounting.rpy(right[:3, :3])]
        left_from = 'TF' if self.use_tf else '~left_to_base'
        self.saved_mounting = {'frames': '%s -> %s' % (mounting.BASE_FRAME, mounting.RIGHT_FRAME), 'xyz_m': xyz,
                               'rpy_rad': rpy, 'laser_left_from': left_from, 'published_on_tf_static': False}
        if self.fixed_transform is None:
            note = ('laser_right mounted in base_footprint, from laser_node\'s calibration of %s UTC (%s; laser_left '
                    'from %s; z, roll and pitch are laser_left\'s: the calibration is planar)'
                    % (time.strftime('%Y-%m-%d %H:%M', time.gmtime()), self.transform_file, left_from))
            urdf, static_tf = mounting.write_mounting(self.transform_file, right, note=note)
            self.saved_mounting.update(urdf_file=urdf, static_transform_publisher_file=static_tf)
        if self.tf_broadcaster is not None:
            mountings = [(mounting.RIGHT_FRAME, right)]
            if not self.use_tf:  # with ~use_tf laser_left is on TF already, from the robot's description
                mountings.append((mounting.LEFT_FRAME, self.left_to_base_matrix))
            # One message: a latched /tf_static publisher keeps only its last one.
            self.tf_broadcaster.sendTransform([transform_stamped(child, m) for child, m in mountings])
            self.saved_mounting['published_on_tf_static'] = True

    def report(self):
        return report(self.calibrator.history, self.params, self.wall_started, time.time(),
                      self.transform_file if self.fixed_transform is None else None, self.reference_file,
                      self.saved_cycle, None if self.saved else self.exit_reason)

    def write_report(self, path):
        data = self.report()
        if self.saved_mounting is not None and self.saved:
            data['laser_right_mounting'] = dict(self.saved_mounting)
        return write_report(path, data)

    def finish(self, error):
        if self.done.is_set():
            return
        self.exit_reason = error
        self.done.set()
        write_final_report(self)
        if error:
            rospy.logerr('laser_calibration: %s%s', error,
                         '' if not self.saved else ' (an earlier accepted cycle was saved)')
        rospy.signal_shutdown('calibration finished')


def write_final_report(node):
    """The report at the end of a run: over the saved one's, or beside it as <report>.refused.yaml when the run
    saved nothing (a run that saved nothing must not overwrite the report of the files it kept); logged."""
    try:
        root, ext = os.path.splitext(node.report_file)
        data = node.write_report(node.report_file if node.saved else root + '.refused' + ext)
        rospy.loginfo('laser_calibration report:\n%s', report_text(data))
    except (OSError, ValueError) as exc:
        rospy.logerr('laser_calibration: could not write the report: %s', exc)


# [s] of scan stamps fed to the averages at a time. A turn between batches shows in the first chunk that
# holds a scan after it (one scan of five moves the chunk's mean by a fifth of the turn, far beyond the noise),
# and that chunk is left out: no pose's average holds scans from both sides of a move.
CHUNK_PERIOD = 0.2


class JointCalibrationNode:
    """laser_calibration with ~scanners: every listed scanner's mounting in base_footprint at once.

    The robot stands still: each scanner's scans are averaged beam by beam (no pairing by time), fed in
    chunks of CHUNK_PERIOD of scan stamps, in stamp order, from a worker thread (a cycle takes seconds;
    the callbacks only queue, at most ~scans_per_cycle scans per scanner, the newest). Every
    ~scans_per_cycle scans at the current pose a cycle runs laser_node.calibration.JointCalibrator, which judges the joint result by the same named checks,
    scanner by scanner, then the loop closure. An accepted cycle writes the reference (every scanner at
    the first pose), then mountings.yaml and the report (laser_node.calibration.joint_report), each atomically;
    a refused calibration writes only the report, as <report>.refused.yaml.
    ~cycles and the default length (~cycles 0, laser_node.calibration.stopping) end it as they end the
    two-scanner calibration, with the same exit statuses. With ~poses > 1 the robot is turned in place
    between batches: the chunk in which it turned is left out, the next pose averaged from the one after.
    """

    def __init__(self, values):
        self.scanners = values['scanners']
        if len(self.scanners) < 2:
            raise ParameterError('~scanners lists %d scanner; a joint calibration needs at least 2 (or leave '
                                 '~scanners empty for the two-scanner calibration)' % len(self.scanners))
        if not values['save_transform']:
            raise ParameterError('~save_transform false (a new reference with the transform kept) is the two-'
                                 'scanner calibration\'s; with ~scanners the mountings and the reference are '
                                 'calibrated together: leave ~save_transform true')
        self.cycles, self.max_cycles = values['cycles'], values['max_cycles']
        self.scans_per_cycle, self.scan_timeout = values['scans_per_cycle'], values['scan_timeout']
        self.mountings_file = path_value(values, 'mountings_file')
        self.reference_file = path_value(values, 'reference_file')
        # '' (config/calibration.yaml) = <mountings>_report.yaml beside the mountings file
        self.report_file = (path_value(values, 'report_file') if values['report_file']
                            else os.path.splitext(self.mountings_file)[0] + '_report.yaml')
        for path in (self.reference_file, self.mountings_file, self.report_file):
            problem = files.check_writable(path)
            if problem:
                raise ParameterError('cannot write %s: %s; choose another path (~mountings_file, ~reference_file, '
                                     '~report_file) or fix the permissions' % (path, problem))
        self.calibrator = pipeline.make_joint_calibrator(values)
        self.params = self.calibrator.params
        self.names = [s['name'] for s in self.scanners]
        self.ready = threading.Condition()
        self.cycle_lock = threading.Lock()
        self.queues = [[] for _ in self.scanners]   # (stamp [s], LaserScan) per scanner, in stamp order
        self.cut = None                             # [s] stamps before this go into the next chunk
        self.averaged = 0                           # scans averaged at the current pose since the last cycle
        self.last_scan = [None] * len(self.scanners)  # [s] ROS time of each scanner's last scan
        self.saved = False
        self.saved_cycle = None
        self.exit_reason = None
        self.wall_started = time.time()
        self.done = threading.Event()
        self.warn = ThrottledLog()
        self.pub_combined = rospy.Publisher('calibration/combined_cloud', PointCloud2, queue_size=1, latch=True)
        self.pub_progress = progress_publisher()
        self.topics = [rospy.Subscriber(s['topic'], LaserScan, self.on_scan, k, queue_size=50).resolved_name
                       for k, s in enumerate(self.scanners)]
        self.started = rospy.get_time()
        rospy.Timer(rospy.Duration(1.0), self.check_silence)
        threading.Thread(target=self.work, name='joint_calibration', daemon=True).start()
        rospy.loginfo('laser_calibration: joint calibration of %d scanners (%s; %s held as measured), %s cycles '
                      'of %d scans each, %d pose%s; writing %s and %s', len(self.names), ', '.join(self.topics),
                      self.names[0], self.cycles or 'until the target 1-sigma, at most %d' % self.max_cycles,
                      self.scans_per_cycle, self.params.poses, '' if self.params.poses == 1 else 's',
                      self.reference_file, self.mountings_file)

    def check_silence(self, _event):
        """A scanner silent for ~scan_timeout (from the start, or since its last scan) ends the calibration:
        every cycle needs every scanner's scans."""
        now = rospy.get_time()
        if not self.started:  # simulated time had not begun at start
            self.started = now
        silent = [topic for topic, last in zip(self.topics, self.last_scan)
                  if now - (self.started if last is None else last) >= self.scan_timeout]
        if silent and not self.done.is_set():
            self.finish('no scan received on %s for %.0f s: is the scanner connected and its driver running (or '
                        'its topic in ~scanners right)?' % (' and '.join(silent), self.scan_timeout))

    def on_scan(self, scan, k):
        """A scan of scanner `k`, queued for the worker (laser_node.scan.check_scan refuses a broken one)."""
        problem = check_scan(scan)
        if problem:
            self.warn(rospy.logwarn, (k, problem), 'laser_calibration: dropping a scan from %s, it cannot be '
                      'used: %s' % (self.topics[k], problem))
            return
        if scan.header.frame_id and scan.header.frame_id.lstrip('/') != self.scanners[k]['frame']:
            self.warn(rospy.logwarn, (k, 'frame'), 'laser_calibration: %s comes in frame %s, ~scanners says %s: '
                      'is the list\'s entry for %s right?' % (self.topics[k], scan.header.frame_id,
                                                               self.scanners[k]['frame'], self.names[k]))
        with self.ready:
            self.last_scan[k] = rospy.get_time()
            stamp = scan.header.stamp.to_sec()
            if self.queues[k] and stamp <= self.queues[k][-1][0]:
                return  # out of order or repeated: the averages take each scanner's scans in time order
            self.queues[k].append((stamp, scan))
            if len(self.queues[k]) > self.scans_per_cycle:
                # A cycle takes longer than a batch lasts: the oldest scans go, as the pair's topic queue drops
                # them, so each cycle averages scans of now and a turn is seen in the chunk it happened in.
                del self.queues[k][0]
            self.ready.notify()

    def take_chunk(self):
        """Every scanner's queued scans stamped before the next cut, once every scanner is past it; or None."""
        if not all(self.queues):
            return None
        if self.cut is None:
            self.cut = max(q[0][0] for q in self.queues) + CHUNK_PERIOD
        while all(q[-1][0] >= self.cut for q in self.queues):
            if all(q[0][0] < self.cut for q in self.queues):
                chunk = []
                for k, q in enumerate(self.queues):
                    n = next(i for i, (stamp, _) in enumerate(q) if stamp >= self.cut)
                    chunk.append([scan for _, scan in q[:n]])
                    self.queues[k] = q[n:]
                self.cut += CHUNK_PERIOD
                return chunk
            self.cut += CHUNK_PERIOD  # a scanner has nothing in this stretch: it joins the next one
        return None

    def work(self):
        while not self.done.is_set() and not rospy.is_shutdown():
            with self.ready:
                chunk = self.take_chunk()
                if chunk is None:
                    self.ready.wait(0.5)
                    continue
            run_guarded(self, chunk)

    def run_cycle(self, chunk):
        """A chunk of every scanner's scans into the averages; a cycle once ~scans_per_cycle are in."""
        if self.done.is_set():
            return
        if self.calibrator.add_scans(*chunk, drop_moved=True):
            self.averaged = 0
            rospy.logwarn('laser_calibration: the scene changed (robot moved?): %s', 'pose %d of %d is averaged '
                          'from the next scans' % (min(len(self.calibrator.average.all_poses()), self.params.poses),
                                                   self.params.poses)
                          if self.params.poses > 1 else 'averaging starts again')
            return
        self.averaged += min(len(scans) for scans in chunk)
        if self.averaged < self.scans_per_cycle:
            return
        self.averaged = 0
        result = self.calibrator.cycle()
        (rospy.loginfo if result.accepted else rospy.logwarn)('laser_calibration: %s', result.describe())
        if result.reference is not None:
            self.pub_combined.publish(cloud.points_to_cloud(
                result.reference, Header(stamp=rospy.Time.now(), frame_id=mounting.BASE_FRAME)))
        if self.cycles:
            if result.accepted:
                self.save(result)
            done = len(self.calibrator.history) >= self.cycles
            report_progress(self, result, ('save' if self.saved else 'refuse') if done else 'continue')
            if done:
                self.finish(None if self.saved else 'no cycle was accepted; last: %s' % result.reason)
            return
        end_by_default_length(self, result)

    def save(self, result):
        # Reference first: mountings without their matching reference are worse than the old pair.
        icp.write_pcd(self.reference_file, result.reference)
        self.calibrator.save(result, self.mountings_file)
        self.saved = True
        self.saved_cycle = result
        self.write_report(self.report_file)
        rospy.loginfo('laser_calibration: calibration saved: %s (%d reference points), %s and %s',
                      self.reference_file, len(result.reference), self.mountings_file, self.report_file)

    def write_report(self, path):
        calibrator = self.calibrator
        return write_report(path, joint_report(calibrator.history, self.params, calibrator.names[calibrator.gauge],
                                               self.wall_started, time.time(), self.mountings_file,
                                               self.reference_file, self.saved_cycle,
                                               None if self.saved else self.exit_reason))

    def finish(self, error):
        if self.done.is_set():
            return
        self.exit_reason = error
        self.done.set()
        write_final_report(self)
        if error:
            rospy.logerr('laser_calibration: %s%s', error,
                         '' if not self.saved else ' (an earlier accepted cycle was saved)')
        rospy.signal_shutdown('calibration finished')


def make_node():
    """The joint calibration when ~scanners lists scanners, else the two-scanner one (the default)."""
    values = read_params(pipeline.CALIBRATION)
    return JointCalibrationNode(values) if values['scanners'] else CalibrationNode(values)


def transform_stamped(child, matrix):
    """geometry_msgs/TransformStamped of `child` mounted in base_footprint at the 4x4 `matrix`."""
    from geometry_msgs.msg import TransformStamped
    t = TransformStamped()
    t.header.stamp = rospy.Time.now()
    t.header.frame_id, t.child_frame_id = mounting.BASE_FRAME, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (float(v) for v in matrix[:3, 3])
    (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
     t.transform.rotation.w) = mounting.rotation_quaternion(matrix[:3, :3])
    return t


def main():
    node = run_node('laser_calibration', make_node)
    rospy.spin()
    # The contract: 0 when a calibration was saved, non-zero (with the reason logged) otherwise.
    sys.exit(0 if node.saved else 1)
