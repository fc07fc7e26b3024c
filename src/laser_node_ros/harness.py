"""The process and ROS side of the experiments and of the rostest check nodes.

Processes starts and ends child processes (roscore, roslaunch, rosrun) the
way roslaunch wants; Harness places the simulated robot, watches the
controller's state, reads the ground truth, calibrates and starts the
pipeline. rospy is imported when a Harness is made, so that the runner can
refuse bad arguments without ROS.

Nothing here synchronises by sleeping: wait_for(condition, timeout, what)
waits on the condition with a deadline and names what did not happen;
Harness.watch lets time pass only where the duration is what a check watches.

Topics used by a Harness: simulator/set_pose (geometry_msgs/Pose2D, published),
experiments/trial (std_msgs/String, published, latched), ground_truth/pose
(geometry_msgs/PoseStamped), controller/state (std_msgs/String), odom
(nav_msgs/Odometry: is the base at rest?), laser_left/scan and laser_right/scan or the
scan topics it is given (sensor_msgs/LaserScan: a scan from the pose the robot was put at), and the
calibration and pipeline clouds (sensor_msgs/PointCloud2) for the figures.
"""
import math
import os
import signal
import socket
import subprocess
import threading
import time
from urllib.parse import urlparse

from laser_node import evaluation
from laser_node.geometry import quaternion_yaw, relative_se2
from laser_node_ros.trial_outcome import FINAL_WINDOW, FINISHED, average_pose, finished_at, record_outcome

SCAN_TOPICS = ('laser_left/scan', 'laser_right/scan')
CLOUD_TOPICS = ('calibration/left_cloud', 'calibration/right_cloud', 'calibration/combined_cloud',
                'combined_cloud', 'aligned_reference')
REST_WINDOW = 0.2   # [s] of ROS time of odometry without motion that say the base is at rest


class WaitTimeout(RuntimeError):
    """What was waited for did not happen by the deadline (the message names it)."""


def wait_until(condition, timeout, clock=time.monotonic, period=0.02):
    """condition()'s first true value, polled every `period` [s]; None once `timeout` [s of `clock`] passed.

    `clock` is the clock of the deadline: time.monotonic (wall), or a Harness's
    now (ROS time, simulated when the simulator publishes /clock).
    """
    deadline = clock() + timeout
    while True:
        value = condition()
        if value:
            return value
        if clock() >= deadline:
            return None
        time.sleep(period)


def wait_for(condition, timeout, what, clock=time.monotonic, period=0.02):
    """Wait on condition() with a deadline: its first true value, or WaitTimeout naming `what`."""
    value = wait_until(condition, timeout, clock, period)
    if not value:
        raise WaitTimeout('timed out after %g s waiting for %s' % (timeout, what))
    return value


def package_path(*parts):
    import rospkg
    return os.path.join(rospkg.RosPack().get_path('laser_node'), *parts)


def master_running(uri):
    parsed = urlparse(uri)
    try:
        with socket.create_connection((parsed.hostname, parsed.port or 11311), timeout=0.5):
            return True
    except OSError:
        return False


def stop_group(proc, timeout=15.0):
    """SIGINT to a child started in its own session (roslaunch, roscore, rosbag clean up on it), then SIGKILL."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


class Processes:
    """Child processes started by the run, all ended on exit (SIGINT first, as roslaunch wants)."""

    def __init__(self, log_dir):
        self.log_dir = log_dir
        self.children = []

    def start(self, name, cmd):
        log = open(os.path.join(self.log_dir, name + '.log'), 'ab')
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        self.children.append(proc)
        return proc

    def stop(self, proc, timeout=15.0):
        stop_group(proc, timeout)
        if proc in self.children:
            self.children.remove(proc)

    def stop_all(self):
        for proc in reversed(list(self.children)):
            self.stop(proc)


class Harness:
    """The ROS side of a run: places the robot, watches the controller, reads ground truth."""

    def __init__(self, out_dir, processes, init_node=True, scan_topics=SCAN_TOPICS, cloud_topics=CLOUD_TOPICS):
        """scan_topics: the robot's scanners, each of which must have scanned from a pose `place` put it at
        (the TurtleBot's two by default; the industrial robot's `<name>/scan` for its four). cloud_topics: the
        clouds kept for the figures (save_snapshots, save_calibration_clouds); () for a check that draws none
        (each cloud taken is a cloud deserialised, on a machine the pipeline needs)."""
        import rospy
        from geometry_msgs.msg import Pose2D, PoseStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import String
        self.rospy, self.Pose2D, self.String = rospy, Pose2D, String
        self.out_dir, self.processes = out_dir, processes
        self.lock = threading.Lock()
        self.ground_truth = None          # (t, (x, y, yaw))
        self.trajectory = None            # list being recorded, or None
        self.window = None                # ground-truth poses being averaged, or None
        self.states = []                  # (t, state) of the current trial
        self.scan_stamps = {}             # topic: stamp [s] of its last scan
        self.odom_stamp = None            # stamp [s] of the last odometry
        self.scan_topics = tuple(scan_topics)
        self.still_since = None           # stamp [s] from which odometry shows no motion, or None
        if init_node:
            rospy.init_node('experiments', disable_signals=True)
        self.pub_pose = rospy.Publisher('simulator/set_pose', Pose2D, queue_size=1, latch=True)
        self.pub_trial = rospy.Publisher('experiments/trial', String, queue_size=10, latch=True)
        rospy.Subscriber('ground_truth/pose', PoseStamped, self.on_ground_truth, queue_size=50)
        rospy.Subscriber('controller/state', String, self.on_state, queue_size=10)
        rospy.Subscriber('odom', Odometry, self.on_odometry, queue_size=50)
        for topic in self.scan_topics:
            rospy.Subscriber(topic, LaserScan, self.on_scan, topic, queue_size=1)
        from sensor_msgs.msg import PointCloud2
        self.clouds = {}
        for topic in cloud_topics:
            rospy.Subscriber(topic, PointCloud2, self.on_cloud, topic, queue_size=1, buff_size=2 ** 22)
        self.snapshot_goal = None
        self.snapshots = []

    def on_cloud(self, msg, topic):
        self.clouds[topic] = msg
        if topic == 'aligned_reference' and self.snapshot_goal is not None and self.ground_truth:
            # far at the start, mid-way at half the distance, near within 5 cm
            dx, dy, _ = relative_se2(self.snapshot_goal, self.ground_truth[1])
            distance = math.hypot(dx, dy)
            if not self.snapshots:
                self.snapshot_start = distance
            wanted = [('far: %.2f m from the goal', float('inf')),
                      ('mid-way: %.2f m from the goal', 0.5 * getattr(self, 'snapshot_start', 1.0)),
                      ('near: %.3f m from the goal', 0.05)]
            k = len(self.snapshots)
            live = self.clouds.get('combined_cloud')
            if k < len(wanted) and distance <= wanted[k][1] and live is not None:
                from laser_node.cloud import cloud_to_points
                self.snapshots.append((wanted[k][0] % distance, cloud_to_points(live), cloud_to_points(msg)))

    def snapshots_wanted(self, goal):
        self.snapshot_goal, self.snapshots = goal, []

    def save_snapshots(self, path):
        import numpy as np
        arrays = {'titles': np.array([s[0] for s in self.snapshots])}
        for i, (_, live, aligned) in enumerate(self.snapshots):
            arrays['live_%d' % i], arrays['aligned_%d' % i] = live, aligned
        evaluation.atomic_write(path, lambda tmp: np.savez(open(tmp, 'wb'), **arrays))
        self.snapshot_goal = None

    def save_calibration_clouds(self, path):
        """The calibration's clouds for the figure, if they come within 5 s (the report goes without)."""
        import numpy as np
        from laser_node.cloud import cloud_to_points
        names = ('calibration/left_cloud', 'calibration/right_cloud', 'calibration/combined_cloud')
        if wait_until(lambda: all(n in self.clouds for n in names), 5.0, period=0.05):
            left, right, reference = (cloud_to_points(self.clouds[n]) for n in names)
            evaluation.atomic_write(path, lambda tmp: np.savez(open(tmp, 'wb'), left=left, right=right,
                                                               reference=reference))

    def on_ground_truth(self, msg):
        yaw = quaternion_yaw(msg.pose.orientation)
        sample = (msg.header.stamp.to_sec(), (msg.pose.position.x, msg.pose.position.y, yaw))
        with self.lock:
            self.ground_truth = sample
            if self.trajectory is not None:
                self.trajectory.append((sample[0],) + sample[1])
            if self.window is not None:
                self.window.append(sample[1])

    def on_scan(self, msg, topic):
        # The stamp is the first beam's time: a scan stamped after a placement is wholly from the new pose.
        self.scan_stamps[topic] = msg.header.stamp.to_sec()

    def on_odometry(self, msg):
        t = msg.header.stamp.to_sec()
        twist = msg.twist.twist
        if twist.linear.x or twist.linear.y or twist.angular.z:
            self.still_since = None
        elif self.still_since is None:
            self.still_since = t
        self.odom_stamp = t

    def on_state(self, msg):
        with self.lock:
            self.states.append((self.rospy.get_time(), msg.data))

    def last_state(self, wanted):
        """The controller's last state of those `wanted` in the current trial, or None."""
        with self.lock:
            found = [s for _, s in self.states if s in wanted]
        return found[-1] if found else None

    def now(self):
        return self.rospy.get_time()

    def watch(self, seconds):
        """Let `seconds` of ROS time pass, for a check of what happens meanwhile (the robot stays still...).

        Never to wait for something to happen: wait_for that, with a deadline.
        """
        end = self.now() + seconds
        while self.now() < end and not self.rospy.is_shutdown():
            time.sleep(0.01)

    def wait_ground_truth(self, timeout=30.0):
        # The ROS time too: until the first /clock message it reads 0, and every deadline on it would be wrong.
        wait_for(lambda: self.ground_truth is not None and self.now() > 0.0, timeout,
                 'ground_truth/pose and /clock from the simulator (see %s)'
                 % os.path.join(self.out_dir, 'logs', 'simulator.log'), period=0.05)

    def mean_pose(self, seconds=FINAL_WINDOW):
        """The ground truth averaged over the next `seconds` of ROS time, and over 3 poses at least."""
        with self.lock:
            self.window = []
        end = self.now() + seconds
        try:
            # The deadline is wall time: ROS time stands still when the simulator does.
            wait_for(lambda: self.now() >= end and len(self.window) >= 3, seconds + 30.0,
                     'ground_truth/pose over %g s of ROS time' % seconds, period=0.005)
        finally:
            with self.lock:
                samples, self.window = self.window, None
        return average_pose(samples)

    def at(self, pose, distance=0.005, angle=0.01):
        """The ground truth within `distance` [m] and `angle` [rad] of `pose`."""
        gt = self.ground_truth
        if gt is None:
            return False
        dx, dy, dyaw = relative_se2(pose, gt[1])
        return math.hypot(dx, dy) < distance and abs(dyaw) < angle

    def at_rest(self, since=-math.inf):
        """Odometry, integrated from the wheels, has shown no motion for REST_WINDOW after ROS time `since`."""
        still_since = self.still_since
        return still_since is not None and self.odom_stamp - max(still_since, since) >= REST_WINDOW

    def wait_at_rest(self, timeout=5.0):
        """Until the base has been at rest for REST_WINDOW from now (True), or `timeout` [s of ROS time] has
        passed (False). From now: a command sent just before takes effect up to the actuation latency later."""
        since = self.now()
        return bool(wait_until(lambda: self.at_rest(since), timeout, clock=self.now))

    def place(self, pose):
        """The robot put down at `pose` by the simulator, and a scan of each scanner taken there."""
        self.pub_pose.publish(self.Pose2D(x=pose[0], y=pose[1], theta=pose[2]))
        wait_for(lambda: self.at(pose), 10.0, 'the simulator to put the robot at %s' % (pose,))
        placed = self.ground_truth[0]
        wait_for(lambda: all(self.scan_stamps.get(t, -math.inf) >= placed for t in self.scan_topics), 10.0,
                 'a scan of each scanner from %s' % (pose,))

    def calibrate(self, transform_file, reference_file, cycles, extra=()):
        """Unattended calibration at the current pose; returns the ground-truth pose it was taken at."""
        goal = self.mean_pose(1.0)
        # rosrun, not roslaunch: the node's exit status says whether it saved a calibration.
        subprocess.check_call(['rosparam', 'load', package_path('config', 'calibration.yaml'), '/laser_calibration'])
        cmd = ['rosrun', 'laser_node', 'calibration', '_cycles:=%d' % cycles,
               '_transform_file:=' + transform_file, '_reference_file:=' + reference_file] + list(extra)
        proc = self.processes.start('calibration', cmd)
        proc.wait()  # the node ends by itself after its cycles
        self.processes.stop(proc)
        if proc.returncode != 0:
            raise RuntimeError('the calibration was refused (exit %d): see %s' % (
                proc.returncode, os.path.join(self.out_dir, 'logs', 'calibration.log')))
        return goal

    def start_pipeline(self, transform_file, reference_file, profile='precise', extra=(), autostart=True):
        # autostart: the thesis' experiment, docking as soon as the pipeline runs (the Dock goal autostart sends).
        cmd = ['roslaunch', 'laser_node', 'pipeline.launch', 'transform_file:=' + transform_file,
               'reference_file:=' + reference_file, 'profile:=' + profile,
               'autostart:=%s' % str(autostart).lower()] + list(extra)
        return self.processes.start('pipeline', cmd)

    def dock(self, trial, goal, transform_file, reference_file, timeout):
        """One trial: the robot is placed, the pipeline started and watched until docked."""
        self.place((trial.start_x, trial.start_y, trial.start_yaw))
        with self.lock:
            self.states = []
            self.trajectory = []
        marker = '%s %s %d' % (trial.profile, trial.family, trial.index)
        self.pub_trial.publish(self.String(data=marker + ' start'))
        proc = self.start_pipeline(transform_file, reference_file, trial.profile)
        started = self.now()

        def outcome():
            if proc.poll() is not None:
                return 'pipeline exited (%d)' % proc.returncode
            return self.last_state(FINISHED)

        result = wait_until(outcome, timeout, clock=self.now, period=0.05) or 'timeout'
        with self.lock:
            # When the controller said it, as a replay of the bag sees it: not when this poll woke
            # (up to a period later, three times that in ROS time at speed factor 3).
            ended = finished_at(self.states, self.now())
        self.wait_at_rest()  # measured at rest; a base still moving after a timeout is measured where it is
        final = self.mean_pose()
        # before stopping the pipeline, which takes seconds: a replay averages the window before this marker
        self.pub_trial.publish(self.String(data=marker + ' end ' + result))
        self.processes.stop(proc)
        with self.lock:
            states, trajectory, self.trajectory = list(self.states), self.trajectory, None
        record_outcome(trial, goal, final, states, started, ended, result)
        return trajectory
