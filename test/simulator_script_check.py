#!/usr/bin/python3
"""rostest node: a scripted drive on simulated time ends where the physics says.

Started by test/simulator.test (check:=script) with the simulator publishing
/clock at some speed factor. Drives a fixed Twist sequence on sim time,
then checks the ground-truth end pose against the rospy-free core fed the
same commands at the times they took effect (~applied_command), that the clock ran at the
requested factor, and writes the end pose and a scan to ~result_file, so that
test_simulator_ros.py can compare runs at different speed factors.
"""
import json
import math
import threading
import time
import unittest

import numpy as np
import rospkg
import rospy
import rostest
from geometry_msgs.msg import Pose2D, PoseStamped, Twist, TwistStamped
from sensor_msgs.msg import LaserScan

from laser_node.geometry import wrap_angle
from laser_node.sim import Simulation, load_world
from laser_node_ros.harness import wait_for

START = (2.0, 2.5, 0.0)            # open floor in thesis_dock.yaml
# (duration [s], linear.x [m/s], angular.z [rad/s]): straight, arc, turn on the spot, straight.
# Moderate turn rates: a sim-time client wakes on /clock ticks (10 ms), so each
# segment boundary may come up to ~10 ms late; at 0.5 rad/s that is 5 mrad.
SCRIPT = [(1.0, 0.2, 0.0), (1.0, 0.15, 0.4), (1.2, 0.0, -0.5), (1.0, 0.25, 0.0)]
# Tolerances of the end pose against the core fed the commands as they took
# effect: the ground truth's own noise (0.3 mm, 0.5 mrad) and little more. The
# fault this guards against (inputs applied late after a stall of the simulator
# loop) gave 50 mm and 170 mrad.
POSE_TOLERANCE = 0.003   # [m]
YAW_TOLERANCE = 0.003    # [rad]
COMMAND_PERIOD = 0.05              # [s] a controller's 20 Hz
SETTLE = 1.0                       # [s] after the last command


def command_times():
    total = sum(d for d, _, _ in SCRIPT)
    n = int(round(total / COMMAND_PERIOD))
    out = []
    for k in range(n):
        t, acc = k * COMMAND_PERIOD, 0.0
        for d, v, w in SCRIPT:
            if t < acc + d - 1e-9:
                out.append((t, v, w))
                break
            acc += d
    return out, total


def predicted_end_pose(world, params, applied, settle_until):
    """The same commands through the core alone, at the times they took effect.

    applied: [(t, v, w)] from ~applied_command, seconds after the script's
    start. On a loaded machine a command can reach the simulator tens of ms
    late, as it can reach a real base; replaying what took effect when it did
    judges the physics alone, not the scheduler.
    """
    sim = Simulation(world, dict(params, initial_pose=list(START), actuation_latency=0.0))
    for t, v, w in applied:
        sim.advance_to(t)
        sim.command(t, v, 0.0, w)
    sim.advance_to(settle_until)
    return sim.true_pose()


def scan_noise_z(world, pose, scan):
    """Range errors of a laser_left scan taken at rest at `pose`, in noise sigmas.

    The exact ranges come from the core with noise off; with the noise model of
    config/simulator.yaml (sigma 10 mm up to 1 m, 1 % beyond) z is a standard
    normal: median |z| 0.67, median z 0. A scan from a wrong pose is far off.
    """
    sim = Simulation(world, {'range_noise': False, 'initial_pose': list(pose), 'exact': True})
    sc = sim.scanner('laser_left')
    exact = sc.measure(0.0, np.tile(np.array(pose, dtype=float), (sc.n_beams, 1)),
                       world.segments, world.one_sided).astype(float)
    r = np.asarray(scan.ranges, dtype=float)
    ok = np.isfinite(r) & np.isfinite(exact)
    sigma = np.where(exact[ok] <= 1.0, 0.01, 0.01 * exact[ok])
    return (r[ok] - exact[ok]) / sigma


def yaw_of(q):
    return 2.0 * math.atan2(q.z, q.w)


class ScriptedDrive(unittest.TestCase):

    def test_scripted_drive_ends_at_the_predicted_pose_at_the_requested_speed(self):
        rospy.init_node('simulator_script_check')
        result_file = rospy.get_param('~result_file')
        speed_factor = float(rospy.get_param('/simulator/speed_factor'))
        self.assertTrue(rospy.get_param('/use_sim_time', False), 'the check runs on simulated time')
        lock = threading.Lock()
        latest = {}

        def keep(key):
            def cb(msg):
                with lock:
                    latest[key] = msg
            return cb

        rospy.Subscriber('/ground_truth/pose', PoseStamped, keep('truth'), queue_size=5)
        rospy.Subscriber('/laser_left/scan', LaserScan, keep('scan'), queue_size=2)
        applied = []
        applied_sub = rospy.Subscriber(
            '/simulator/applied_command', TwistStamped,
            lambda m: applied.append((m.header.stamp, m.twist.linear.x, m.twist.angular.z)), queue_size=100)
        cmd = rospy.Publisher('/mobile_base/commands/velocity', Twist, queue_size=10)
        place = rospy.Publisher('/simulator/set_pose', Pose2D, queue_size=1)
        # /clock too: before its first message rospy.Time.now() is 0, and a script timed from 0 would be
        # timed from the epoch (the prediction below then integrated 57 years at 200 Hz, until killed).
        wait_for(lambda: ('truth' in latest and cmd.get_num_connections() and place.get_num_connections()
                          and applied_sub.get_num_connections() and not rospy.Time.now().is_zero()),
                 20.0, 'the simulator to be up and its /clock received')

        def truth_at(pose):
            p = latest['truth'].pose
            return (math.hypot(p.position.x - pose[0], p.position.y - pose[1]) < 0.002
                    and abs(wrap_angle(yaw_of(p.orientation) - pose[2])) < 0.003)

        place.publish(Pose2D(x=START[0], y=START[1], theta=START[2]))
        wait_for(lambda: truth_at(START), 10.0, 'the ground truth at the start %s' % (START,))

        commands, total = command_times()
        t0 = rospy.Time.now()
        wall0 = time.time()
        sent = []
        for t, v, w in commands + [(total, 0.0, 0.0)]:
            wait = (t0 + rospy.Duration(t) - rospy.Time.now()).to_sec()
            if wait > 0.0:
                rospy.sleep(wait)  # the script's own timing, on simulated time
            msg = Twist()
            msg.linear.x, msg.angular.z = v, w
            # The clock is read before publishing: read after, it may already show
            # a /clock tick that the simulator published after it stamped the
            # command's receipt, and the command would seem to act early.
            now = (rospy.Time.now() - t0).to_sec()
            cmd.publish(msg)
            sent.append((now, v, w))
        # The script's last SETTLE s, without commands: the core is predicted to total + SETTLE too.
        rospy.sleep(SETTLE)
        settled = rospy.Time.now()
        sim_elapsed = (settled - t0).to_sec()
        achieved = sim_elapsed / (time.time() - wall0)
        # a full scan taken at rest: its stamp is its first beam's time
        wait_for(lambda: 'scan' in latest and latest['scan'].header.stamp >= settled
                 and latest['truth'].header.stamp >= settled,
                 10.0, 'a scan taken after the drive')
        with lock:
            truth, scan = latest['truth'], latest['scan']
        pose = (truth.pose.position.x, truth.pose.position.y, yaw_of(truth.pose.orientation))

        pkg = rospkg.RosPack().get_path('laser_node')
        world = load_world(pkg + '/config/worlds/thesis_dock.yaml')
        params = {k: rospy.get_param('/simulator/' + k) for k in
                  ('wheel_slip_sigma', 'max_linear_acceleration', 'max_angular_acceleration',
                   'actuation_latency', 'wheel_dead_band', 'command_timeout', 'exact')}
        self.assertTrue(params['exact'], 'simulator.test runs the ideal robot: the prediction assumes it')
        took_effect = [((stamp - t0).to_sec(), v, w) for stamp, v, w in applied if stamp >= t0]
        self.assertEqual(len(took_effect), len(sent), 'every command sent took effect once')
        self.assertTrue(all(0.0 <= t <= total + SETTLE for t, _, _ in took_effect),
                        'commands took effect outside the script: %r' % (took_effect[:3],))
        expected = predicted_end_pose(world, params, took_effect, total + SETTLE)
        z = scan_noise_z(world, pose, scan)
        lateness = max(s[0] - c[0] for s, c in zip(sent, commands + [(total, 0.0, 0.0)]))
        latency = [a[0] - s[0] for a, s in zip(took_effect, sent)]
        with open(result_file, 'w') as f:
            json.dump({'speed_factor': speed_factor, 'achieved_speed_factor': achieved,
                       'pose': pose, 'predicted_pose': expected, 'max_command_lateness': lateness,
                       'command_latency': [min(latency), float(np.median(latency)), max(latency)],
                       'scan_median_abs_z': float(np.median(np.abs(z))), 'scan_median_z': float(np.median(z)),
                       'scan_ranges': [r if math.isfinite(r) else None for r in scan.ranges]}, f)

        self.assertGreater(achieved, 0.85 * speed_factor, 'the simulated clock ran slower than asked')
        self.assertLess(achieved, 1.1 * speed_factor)
        # Commands take effect actuation_latency after receipt: never sooner (the
        # simulator's clock is never behind the /clock this node sees), rarely much
        # later (delivery). The stall fault showed here: 0.7 s.
        lag = float(params['actuation_latency'])
        self.assertGreaterEqual(min(latency), lag - 1e-6, 'a command took effect too early')
        self.assertLess(float(np.median(latency)), lag + 0.03, 'commands take effect late')
        self.assertLess(max(latency), lag + 0.3, 'a command took effect %.3f s after it was sent' % max(latency))
        self.assertLess(math.hypot(pose[0] - expected[0], pose[1] - expected[1]), POSE_TOLERANCE,
                        'end %r, predicted %r' % (pose, expected))
        self.assertLess(abs(wrap_angle(pose[2] - expected[2])), YAW_TOLERANCE,
                        'end %r, predicted %r' % (pose, expected))
        self.assertTrue(np.isfinite(scan.ranges).sum() > 300)
        # the scan at rest is the exact one at the end pose plus the range noise
        self.assertLess(np.median(np.abs(z)), 1.0)
        self.assertLess(abs(np.median(z)), 0.3)


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'simulator_script', ScriptedDrive)
