#!/usr/bin/python3
"""rostest node: bad input gives one clear message, never a crash, a frozen node or motion.

For every bad input the node under test is fed it between
good messages and must: stay alive, keep processing the good messages that
follow, say so once (throttled, however many bad messages come), and never
let a Target enable motion (no non-zero Twist; an untrusted Target).
"""
import math
import os
import sys
import tempfile
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan, PointCloud2, PointField
from std_msgs.msg import Header, String

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from docking_fixtures import write_calibration  # noqa: E402
from rostest_util import start_all_captured  # noqa: E402
from laser_node import cloud, icp  # noqa: E402
from laser_node.msg import Target  # noqa: E402
from laser_node_ros.harness import Harness, Processes, wait_for, wait_until  # noqa: E402

BEAMS = 682
GOOD_RANGES = [1.0] * BEAMS  # a round room: points in both scanners, no dock


def scan(frame, ranges, stamp, **fields):
    msg = LaserScan()
    msg.header.frame_id, msg.header.stamp = frame, stamp
    msg.angle_min, msg.angle_max, msg.angle_increment = -2.08621, 2.09235, 0.00613592
    msg.time_increment, msg.scan_time, msg.range_min, msg.range_max = 9.765625e-05, 0.1, 0.02, 5.6
    msg.ranges = ranges
    for name, value in fields.items():
        setattr(msg, name, value)
    return msg


# (name, LaserScan fields, the reason logged): scans a faulty driver publishes.
BAD_SCANS = [
    ('angle_min NaN', dict(angle_min=math.nan), 'scan angle_min is nan'),
    ('angle_max inf', dict(angle_max=math.inf), 'scan angle_max is inf'),
    ('angle_increment 0', dict(angle_increment=0.0), 'scan angle_increment is 0'),
    ('wrong length', dict(ranges=[1.0] * 500), 'scan has 500 ranges'),
    ('no ranges', dict(ranges=[]), 'scan has no ranges'),
    ('range_min above range_max', dict(range_min=6.0), 'is not below range_max'),
]
# Beams without a return: valid scans (the beams are dropped), no warning.
EMPTY_SCANS = [('nan', [math.nan] * BEAMS), ('inf', [math.inf] * BEAMS), ('error codes', [0.0] * BEAMS),
               ('mixed', [math.nan, math.inf, -1.0, 0.0, 1e9] * (BEAMS // 5) + [1.0, 1.0])]


def read(path):
    with open(path) as f:
        return f.read()


def refusing_commands(out, transform, reference):
    """{check: [(command, words its one FATAL line must hold or path its message must name)]}: nodes that
    must refuse their parameters or files and end by themselves (the bad files are written into `out`)."""
    corrupt = os.path.join(out, 'corrupt.pcd')
    with open(corrupt, 'w') as f:
        f.write('# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nthis is not a point cloud\n')
    missing = os.path.join(out, 'nowhere', 'transform.txt')
    mirrored = os.path.join(out, 'mirrored.txt')
    with open(mirrored, 'w') as f:
        f.write('1 0 0 0\n0 -1 0 0\n0 0 1 0\n0 0 0 1\n')
    absurd = os.path.join(out, 'absurd.txt')
    with open(absurd, 'w') as f:
        f.write('1 0 0 1e300\n0 1 0 0\n0 0 1 0\n0 0 0 1\n')
    parameters = [
        (['controller', '_rate:=0'], '~rate'),
        (['controller', '_rate:=-5'], '~rate'),
        (['controller', '_profile:=fast'], '~profile'),
        (['controller', '_profile:=thesis', '_base:=holonomic'], '~profile thesis cannot drive ~base holonomic'),
        (['scan_combiner', '_crop_radius:=-1.0', '_transform_file:=' + transform], '~crop_radius'),
        (['scan_combiner', '_self_filter_radius:=3.0', '_transform_file:=' + transform], '~self_filter_radius'),
        (['aligner', '_min_inlier_fraction:=2', '_reference_file:=' + reference], '~min_inlier_fraction'),
        (['aligner', '_lost_fitness:=-0.1', '_reference_file:=' + reference], '~lost_fitness'),
        (['calibration', '_cycles:=-1'], '~cycles'),
        (['calibration', '_cycles:=1'], '1 can never succeed'),
        (['simulator', '_robot_radius:=0.0'], '~robot_radius must be > 0.0 and <= 5.0 [m], got 0.0'),
        (['simulator', '_wheel_scale_errors:=[0.5, 0.0]'], '~wheel_scale_errors'),
    ]
    transforms = [(missing, 'does not exist'), (mirrored, 'mirror image'), (absurd, 'not a mounting')]
    return {
        'parameters': [(['rosrun', 'laser_node', args[0], '__name:=refused_%d' % i] + args[1:], words)
                       for i, (args, words) in enumerate(parameters)],
        'transforms': [(['rosrun', 'laser_node', 'scan_combiner', '__name:=combiner_transform_%d' % i,
                         '_transform_file:=' + path], (path, words)) for i, (path, words) in enumerate(transforms)],
        'corrupt reference': [(['rosrun', 'laser_node', 'aligner', '__name:=aligner_corrupt',
                                '_reference_file:=' + corrupt], corrupt)],
    }


def odometry(stamp, x=0.0):
    o = Odometry()
    o.header.stamp, o.header.frame_id, o.child_frame_id = stamp, 'odom', 'base_footprint'
    o.pose.pose.position.x = x
    o.pose.pose.orientation.w = 1.0
    return o


class BadInputCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('bad_input_check')
        cls.out = tempfile.mkdtemp(prefix='laser_node_bad_input_')
        cls.logs = os.path.join(cls.out, 'logs')
        os.makedirs(cls.logs)
        cls.transform, cls.reference, _ = write_calibration(cls.out)
        cls.commands = []
        rospy.Subscriber('/mobile_base/commands/velocity', Twist,
                         lambda m: cls.commands.append((m.linear.x, m.angular.z)))
        cls.scan_pubs = {side: rospy.Publisher('/laser_%s/scan' % side, LaserScan, queue_size=5)
                         for side in ('left', 'right')}
        cls.odom = rospy.Publisher('/odom', Odometry, queue_size=5)
        cls.clouds = []
        rospy.Subscriber('/combined_cloud', PointCloud2, lambda m: cls.clouds.append(m), queue_size=5,
                         buff_size=2 ** 22)
        # The refusing nodes end by themselves and time nothing: they start now, in the background, while
        # the checks that feed messages (with generous waits) run; each check below reads its own.
        cases = [(check, command, expected) for check, commands in
                 refusing_commands(cls.out, cls.transform, cls.reference).items() for command, expected in commands]
        cls.refused = {}
        for (check, command, expected), result in zip(cases, start_all_captured([c for _, c, _ in cases])):
            cls.refused.setdefault(check, []).append((expected, result))

    def refusals(self, check):
        """[(what is expected, (exit status, output))] of `check`'s refusing commands (setUpClass started them)."""
        return [(expected, result.result()) for expected, result in self.refused[check]]

    def setUp(self):
        self.processes = Processes(self.logs)

    def tearDown(self):
        self.processes.stop_all()

    def publish_scans(self, seconds, **fields):
        """Scans from both scanners at 10 Hz (with odometry) for `seconds`; `fields` spoil them."""
        ranges = fields.pop('ranges', GOOD_RANGES)
        end = time.time() + seconds
        while time.time() < end:
            stamp = rospy.Time.now()
            self.odom.publish(odometry(stamp))
            for side, pub in self.scan_pubs.items():
                pub.publish(scan('laser_' + side, ranges, stamp, **fields))
            time.sleep(0.1)  # the scanners' 10 Hz

    def assert_alive_and_quiet(self, proc, log_name):
        log = read(os.path.join(self.logs, log_name))
        self.assertIsNone(proc.poll(), 'the node died:\n' + log[-3000:])
        self.assertNotIn('Traceback', log)
        return log

    # ------------------------------------------------------------------ scan_combiner (and the pipeline behind it)
    def test_bad_scans_are_dropped_once_said_and_good_ones_still_combined(self):
        h = Harness(self.out, self.processes, init_node=False)
        proc = h.start_pipeline(self.transform, self.reference)
        del self.commands[:]
        wait_for(lambda: (self.publish_scans(0.3) or self.clouds), 60, 'the first combined cloud')
        for name, fields, _ in BAD_SCANS:
            for _repeat in range(2):  # twice: said once however often it comes
                self.publish_scans(0.6, **fields)
                before = len(self.clouds)
                wait_for(lambda: (self.publish_scans(0.2) or len(self.clouds) > before), 10,
                         'a combined cloud from good scans after %s' % name)
        for name, ranges in EMPTY_SCANS:
            self.publish_scans(0.5, ranges=ranges)
        before = len(self.clouds)
        wait_for(lambda: (self.publish_scans(0.2) or len(self.clouds) > before), 10, 'a cloud after the last case')
        log = self.assert_alive_and_quiet(proc, 'pipeline.log')
        self.assertTrue(self.commands, 'the controller published nothing: a zero Twist is expected')
        self.assertEqual([c for c in self.commands if c != (0.0, 0.0)], [])
        for name, _, reason in BAD_SCANS:
            for side in ('left', 'right'):
                lines = [l for l in log.splitlines() if 'dropping a scan from /laser_%s/scan' % side in l
                         and reason in l]
                self.assertEqual(len(lines), 1, '%s on %s: %d lines (expected one):\n%s'
                                 % (name, side, len(lines), '\n'.join(lines)))

    # ------------------------------------------------------------------ aligner
    def test_bad_clouds_give_untrusted_targets_and_one_error_each(self):
        targets = {}
        rospy.Subscriber('/target', Target, lambda m: targets.__setitem__(m.header.stamp.to_nsec(), m))
        pub = rospy.Publisher('/combined_cloud', PointCloud2, queue_size=5)
        reference = icp.read_pcd(self.reference)[:, :2]
        labels = [0] * (len(reference) // 2) + [1] * (len(reference) - len(reference) // 2)
        proc = self.processes.start('aligner_clouds', ['rosrun', 'laser_node', 'aligner', '__name:=aligner_clouds',
                                                       '_reference_file:=' + self.reference])

        def send(spoil=None):
            stamp = rospy.Time.now()
            msg = cloud.points_to_cloud(reference, Header(stamp=stamp, frame_id='base_footprint'), scanner=labels)
            if spoil:
                spoil(msg)
            pub.publish(msg)
            return stamp.to_nsec()

        def answered(stamp):
            return lambda: stamp in targets

        def trusted_after_good():
            stamp = send()
            return wait_until(answered(stamp), 2.0) and math.isfinite(targets[stamp].fitness_score)

        def field(msg, name):
            return next(f for f in msg.fields if f.name == name)

        wait_for(trusted_after_good, 90, 'a trusted Target on the reference itself (acquisition)')
        cases = [
            ('x datatype 42', lambda m: setattr(field(m, 'x'), 'datatype', 42), "datatype 42"),
            ('scanner datatype 0', lambda m: setattr(field(m, 'scanner'), 'datatype', 0), 'datatype 0'),
            ('scanner float32', lambda m: setattr(field(m, 'scanner'), 'datatype', PointField.FLOAT32), 'integer'),
            ('scanner beyond the point', lambda m: setattr(field(m, 'scanner'), 'offset', 200), 'does not fit'),
            ('data cut short', lambda m: setattr(m, 'data', m.data[:100]), 'bytes of data'),
        ]
        for name, spoil, _ in cases:
            for _repeat in range(3):
                stamp = send(spoil)
                wait_for(answered(stamp), 10, 'the Target of the cloud with %s' % name)
                self.assertFalse(math.isfinite(targets[stamp].fitness_score),
                                 'a cloud with %s gave a trusted Target' % name)
                wait_for(trusted_after_good, 20, 'a trusted Target on a good cloud after one with %s' % name)
        log = self.assert_alive_and_quiet(proc, 'aligner_clouds.log')
        for name, _, words in cases:
            lines = [l for l in log.splitlines() if 'unusable combined cloud' in l and words in l]
            self.assertEqual(len(lines), 1, '%s: %d lines (expected one):\n%s' % (name, len(lines), '\n'.join(lines)))

    # ------------------------------------------------------------------ controller
    def test_targets_and_odometry_with_nan_never_move_the_robot(self):
        commands, states = [], []
        rospy.Subscriber('/bad_input/cmd_vel', Twist, lambda m: commands.append((m.linear.x, m.angular.z)))
        rospy.Subscriber('/controller_nan/state', String, lambda m: states.append(m.data))
        pub = rospy.Publisher('/target', Target, queue_size=5)
        # autostart: the controller sends itself a Dock goal at start and drives from the Targets, as the thesis'
        # experiment.
        proc = self.processes.start('controller_nan', ['rosrun', 'laser_node', 'controller', '__name:=controller_nan',
                                                       'cmd_vel:=/bad_input/cmd_vel', '_autostart:=true'])

        def send(seconds, x=0.5, y=0.0, angle=0.0, fitness=1e-6, odom_x=0.0):
            end = time.time() + seconds
            while time.time() < end:
                stamp = rospy.Time.now()
                self.odom.publish(odometry(stamp, odom_x))
                pub.publish(Target(header=Header(stamp=stamp, frame_id='base_footprint'), x=x, y=y, angle=angle,
                                   fitness_score=fitness))
                time.sleep(0.05)  # a stream at 20 Hz, not a wait

        wait_for(lambda: states, 60, 'the controller state')
        bad = [dict(x=math.nan), dict(y=math.inf), dict(angle=-math.inf), dict(fitness=math.nan),
               dict(odom_x=math.nan, fitness=math.inf)]
        for fields in bad * 2:
            send(0.5, **fields)
        wait_for(lambda: len(commands) > 10, 10, 'the controller to keep publishing (zero) Twists')
        moved = [c for c in commands if c != (0.0, 0.0)]
        self.assertEqual(moved, [], 'bad Targets or odometry moved the robot')
        # a good Target (0.5 m ahead, trusted) after them: the controller must drive
        wait_for(lambda: (send(0.2) or any(c != (0.0, 0.0) for c in commands)), 20,
                 'motion on a good Target after the bad ones')
        log = self.assert_alive_and_quiet(proc, 'controller_nan.log')
        self.assertEqual(len([l for l in log.splitlines() if 'a Target with a NaN or inf field' in l]), 1, log)
        self.assertEqual(len([l for l in log.splitlines() if 'dropping odometry' in l]), 1, log)

    # ------------------------------------------------------------------ laser_calibration
    def test_bad_scans_do_not_stop_the_calibration(self):
        left_clouds = []
        rospy.Subscriber('/calibration/left_cloud', PointCloud2, lambda m: left_clouds.append(m), queue_size=2,
                         buff_size=2 ** 22)
        out = os.path.join(self.out, 'calibration_bad_scans')
        proc = self.processes.start('calibration_scans', [
            'rosrun', 'laser_node', 'calibration', '__name:=calibration_scans', '_scans_per_cycle:=5',
            '_transform_file:=' + os.path.join(out, 'transform.txt'),
            '_reference_file:=' + os.path.join(out, 'reference.pcd')])
        wait_for(lambda: os.path.getsize(os.path.join(self.logs, 'calibration_scans.log')) > 0 and
                 'cycles of' in read(os.path.join(self.logs, 'calibration_scans.log')), 60, 'the calibration to start')
        for name, fields, _ in BAD_SCANS:
            for _repeat in range(2):
                self.publish_scans(0.5, **fields)
                before = len(left_clouds)
                wait_for(lambda: (self.publish_scans(0.2) or len(left_clouds) > before), 30,
                         'a calibration cycle on good scans after %s' % name)
        log = self.assert_alive_and_quiet(proc, 'calibration_scans.log')
        for name, _, reason in BAD_SCANS:
            lines = [l for l in log.splitlines() if 'dropping a scan pair' in l and reason in l]
            # both topics may be named; each once
            for topic in ('/laser_left/scan', '/laser_right/scan'):
                self.assertLessEqual(len([l for l in lines if topic in l]), 1, '\n'.join(lines))
            self.assertGreaterEqual(len(lines), 1, '%s was not reported' % name)

    # ------------------------------------------------------------------ parameters refused at start
    def test_values_outside_their_range_refuse_the_node_in_one_line(self):
        for words, (status, output) in self.refusals('parameters'):
            self.assertEqual(status, 1, output)
            self.assertNotIn('Traceback', output)
            lines = [l for l in output.splitlines() if words in l]
            self.assertEqual(len(lines), 1, output)
            self.assertIn('FATAL', lines[0], output)

    def test_a_misspelt_parameter_is_warned_about_with_the_right_name(self):
        proc = self.processes.start('combiner_typo', ['rosrun', 'laser_node', 'scan_combiner', '__name:=combiner_typo',
                                                      '_crop_raduis:=1.0', '_transform_file:=' + self.transform])
        path = os.path.join(self.logs, 'combiner_typo.log')
        wait_for(lambda: 'crop' in read(path) and 'transform' in read(path), 60, 'the scan_combiner to start')
        log = self.assert_alive_and_quiet(proc, 'combiner_typo.log')
        self.assertIn('~crop_raduis (did you mean ~crop_radius?)', log)

    def test_the_thesis_profile_via_rosrun_runs_the_thesis_gate(self):
        proc = self.processes.start('controller_thesis', ['rosrun', 'laser_node', 'controller',
                                                          '__name:=controller_thesis', '_profile:=thesis',
                                                          'cmd_vel:=/bad_input/thesis_cmd_vel'])
        path = os.path.join(self.logs, 'controller_thesis.log')
        wait_for(lambda: 'fitness threshold' in read(path), 60, 'the controller to start')
        log = self.assert_alive_and_quiet(proc, 'controller_thesis.log')
        self.assertIn('profile thesis, fitness threshold 0.01 m^2', log)

    def test_profile_fast_via_roslaunch_is_refused(self):
        proc = self.processes.start('pipeline_fast', [
            'roslaunch', 'laser_node', 'pipeline.launch', 'profile:=fast', 'transform_file:=' + self.transform,
            'reference_file:=' + self.reference, 'cmd_vel:=/bad_input/fast_cmd_vel'])
        path = os.path.join(self.logs, 'pipeline_fast.log')
        wait_for(lambda: proc.poll() is not None, 90, 'roslaunch to stop after the controller refused profile fast')
        log = read(path)
        self.assertIn("~profile must be one of 'precise', 'thesis', 'holonomic', got 'fast'", log)
        self.assertNotIn('Traceback', log)

    # ------------------------------------------------------------------ files
    def test_corrupt_reference_is_refused_clearly(self):
        [(corrupt, (status, output))] = self.refusals('corrupt reference')
        self.assertEqual(status, 1, output)
        self.assertIn(corrupt, output)
        self.assertIn('calibration', output)
        self.assertNotIn('Traceback', output)

    def test_missing_mirrored_or_absurd_transform_is_refused_clearly(self):
        for (path, words), (status, output) in self.refusals('transforms'):
            self.assertEqual(status, 1, output)
            self.assertIn(words, output)
            self.assertIn(path, output)
            self.assertIn('calibration', output)
            self.assertNotIn('Traceback', output)


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'bad_input_check', BadInputCheck)
