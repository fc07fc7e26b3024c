"""experiments: the thesis' docking experiments (chapters 5 and 6) in the simulator.

Calibrates at the goal, then docks from the start families (near and far on
the dock axis, along the left and the right board), N trials each, and
measures every final deviation on the ground truth. Writes, into --out:
trials.csv (every trial; a run interrupted and started again with --resume
keeps the trials already done), report.md (tables 6.1-6.5 analogues) and
PNG figures. --demo docks once from ~1 m and draws the trajectory.

Starts what it needs: a ROS master if none is running, the simulator (with
/clock at --speed-factor), the unattended calibration, and pipeline.launch
for each trial. With --replay BAG the same table is made from a recorded run
(rosbag record /ground_truth/pose /controller/state /experiments/trial).

Usage: rosrun laser_node experiments [--trials N] [--families near,far,left,right]
       [--profile precise|thesis] [--compare] [--out DIR] [--seed S] [--resume]
       [--speed-factor F] [--world FILE] [--demo] [--replay BAG]

Topics used: simulator/set_pose (geometry_msgs/Pose2D, published), ground_truth/pose
(geometry_msgs/PoseStamped), controller/state (std_msgs/String), experiments/trial
(std_msgs/String, published: 'profile family index start|end' markers for a recording).
"""
import argparse
import collections
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from urllib.parse import urlparse

import yaml

from laser_node import evaluation
from laser_node.geometry import quaternion_yaw, relative_se2

REPLAY_TOPICS = ('/ground_truth/pose', '/controller/state', '/experiments/trial')
FINAL_WINDOW = 0.5  # [s] of ROS time the final pose is averaged over: the ground truth is noisy, as Vicon is


def average_pose(samples):
    x = sum(s[0] for s in samples) / len(samples)
    y = sum(s[1] for s in samples) / len(samples)
    yaw = math.atan2(sum(math.sin(s[2]) for s in samples), sum(math.cos(s[2]) for s in samples))
    return x, y, yaw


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

    def __init__(self, out_dir, processes, init_node=True):
        import rospy
        from geometry_msgs.msg import Pose2D, PoseStamped
        from std_msgs.msg import String
        self.rospy, self.Pose2D, self.String = rospy, Pose2D, String
        self.out_dir, self.processes = out_dir, processes
        self.lock = threading.Lock()
        self.ground_truth = None          # (t, (x, y, yaw))
        self.trajectory = None            # list being recorded, or None
        self.states = []                  # (t, state) of the current trial
        if init_node:
            rospy.init_node('experiments', disable_signals=True)
        self.pub_pose = rospy.Publisher('simulator/set_pose', Pose2D, queue_size=1, latch=True)
        self.pub_trial = rospy.Publisher('experiments/trial', String, queue_size=10, latch=True)
        rospy.Subscriber('ground_truth/pose', PoseStamped, self.on_ground_truth, queue_size=50)
        rospy.Subscriber('controller/state', String, self.on_state, queue_size=10)
        from sensor_msgs.msg import PointCloud2
        self.clouds = {}
        for topic in ('calibration/left_cloud', 'calibration/right_cloud', 'calibration/combined_cloud',
                      'combined_cloud', 'aligned_reference'):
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
        import numpy as np
        from laser_node.cloud import cloud_to_points
        deadline = time.time() + 5.0
        names = ('calibration/left_cloud', 'calibration/right_cloud', 'calibration/combined_cloud')
        while not all(n in self.clouds for n in names) and time.time() < deadline:
            time.sleep(0.05)
        if all(n in self.clouds for n in names):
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

    def on_state(self, msg):
        with self.lock:
            self.states.append((self.rospy.get_time(), msg.data))

    def now(self):
        return self.rospy.get_time()

    def sleep(self, seconds):
        """Sleep in ROS time (sim time when the simulator runs faster than real time)."""
        end = self.now() + seconds
        while self.now() < end and not self.rospy.is_shutdown():
            time.sleep(0.01)

    def wait_ground_truth(self, timeout=30.0):
        start = time.time()
        while self.ground_truth is None:
            if time.time() - start > timeout:
                raise RuntimeError('no ground_truth/pose from the simulator within %.0f s: see %s'
                                   % (timeout, os.path.join(self.out_dir, 'logs', 'simulator.log')))
            time.sleep(0.05)

    def mean_pose(self, seconds=FINAL_WINDOW):
        samples = []
        end = self.now() + seconds
        last = None
        while self.now() < end or len(samples) < 3:
            gt = self.ground_truth
            if gt is not None and gt is not last:
                samples.append(gt[1])
                last = gt
            time.sleep(0.005)
        return average_pose(samples)

    def place(self, pose):
        self.pub_pose.publish(self.Pose2D(x=pose[0], y=pose[1], theta=pose[2]))
        start = time.time()
        while True:
            gt = self.ground_truth
            if gt is not None:
                dx, dy, dyaw = relative_se2(pose, gt[1])
                if math.hypot(dx, dy) < 0.005 and abs(dyaw) < 0.01:
                    break
            if time.time() - start > 10.0:
                raise RuntimeError('the simulator did not put the robot at %s' % (pose,))
            time.sleep(0.02)
        self.sleep(0.5)  # fresh scans from the new pose

    def calibrate(self, transform_file, reference_file, cycles, extra=()):
        """Unattended calibration at the current pose; returns the ground-truth pose it was taken at."""
        goal = self.mean_pose(1.0)
        # rosrun, not roslaunch: the node's exit status says whether it saved a calibration.
        subprocess.check_call(['rosparam', 'load', package_path('config', 'calibration.yaml'), '/laser_calibration'])
        cmd = ['rosrun', 'laser_node', 'calibration', '_cycles:=%d' % cycles,
               '_transform_file:=' + transform_file, '_reference_file:=' + reference_file] + list(extra)
        proc = self.processes.start('calibration', cmd)
        while proc.poll() is None:
            time.sleep(0.1)
        self.processes.stop(proc)
        if proc.returncode != 0:
            raise RuntimeError('the calibration was refused (exit %d): see %s' % (
                proc.returncode, os.path.join(self.out_dir, 'logs', 'calibration.log')))
        return goal

    def start_pipeline(self, transform_file, reference_file, profile='precise', extra=()):
        cmd = ['roslaunch', 'laser_node', 'pipeline.launch', 'transform_file:=' + transform_file,
               'reference_file:=' + reference_file, 'profile:=' + profile] + list(extra)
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
        result = 'timeout'
        while self.now() - started < timeout:
            if proc.poll() is not None:
                result = 'pipeline exited (%d)' % proc.returncode
                break
            final_states = [s for _, s in self.states if s in ('docked', 'failed')]
            if final_states:
                result = final_states[-1]
                break
            time.sleep(0.05)
        ended = self.now()
        self.sleep(1.0)  # let the base come to rest before measuring
        final = self.mean_pose()
        # before stopping the pipeline, which takes seconds: a replay averages the window before this marker
        self.pub_trial.publish(self.String(data=marker + ' end ' + result))
        self.processes.stop(proc)
        with self.lock:
            states, trajectory, self.trajectory = list(self.states), self.trajectory, None
        trial.final_x, trial.final_y, trial.final_yaw = final
        trial.error_x_mm, trial.error_y_mm, trial.position_error_mm, trial.heading_error_deg = \
            evaluation.final_error(goal, final)
        trial.time_s = ended - docking_began(states, started)
        trial.phases = phase_durations(states, ended)
        trial.result = result
        return trajectory


def docking_began(states, launched):
    """When the docking began: the controller's first state (it is up and searching), else the launch.

    Starting three nodes costs seconds of wall time, more of ROS time at a
    speed factor above 1, and says nothing of the docking.
    """
    return states[0][0] if states else launched


def phase_durations(states, end):
    parts = []
    for i, (t, state) in enumerate(states):
        t_next = states[i + 1][0] if i + 1 < len(states) else end
        parts.append('%s %.1fs' % (state, t_next - t))
    return '; '.join(parts)


def parse(argv):
    parser = argparse.ArgumentParser(prog='rosrun laser_node experiments', description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, help='trials per family (default: config/experiments.yaml)')
    parser.add_argument('--families', default='near,far,left,right')
    parser.add_argument('--profile', default='precise', choices=('precise', 'thesis'))
    parser.add_argument('--compare', action='store_true', help='run both profiles, one report')
    parser.add_argument('--out', default='laser_node_experiments', help='output folder')
    parser.add_argument('--seed', type=int)
    parser.add_argument('--resume', action='store_true', help='keep the trials already in --out')
    parser.add_argument('--speed-factor', type=float, default=2.0,
                        help='simulated seconds per wall second (the simulator publishes /clock)')
    parser.add_argument('--world', help='world YAML (default config/worlds/thesis_dock.yaml)')
    parser.add_argument('--config', help='experiment YAML (default config/experiments.yaml)')
    parser.add_argument('--demo', action='store_true', help='one docking from ~1 m, with a trajectory plot')
    parser.add_argument('--replay', help='make the report from a rosbag of a run instead')
    return parser.parse_args(argv)


def refuse(message):
    # one line: a YAML parser's message spans several
    print('experiments: ' + ' '.join(line.strip() for line in message.splitlines()), file=sys.stderr)
    return 2


def _config_rows():
    from laser_node.params import Param
    return [Param('trials', 10, '', 'trials per family', low=1),
            Param('seed', 2019, '', "random seed of the start poses and of the simulated robot's errors"),
            Param('trial_timeout', 150.0, 's', 'a trial not docked by then has failed', low=0.0, low_open=True),
            # the calibration accepts a cycle that agrees with the one before it: 1 cycle never succeeds
            Param('calibration_cycles', 6, '', 'cycles of the unattended calibration', low=2),
            Param('calibration_scans_per_cycle', 30, '', 'scan pairs per calibration cycle', low=1)]


def load_config(path):
    """The experiment YAML (families, trials, ...), checked; RuntimeError says what is wrong and where."""
    from laser_node.params import ParameterError, check_values
    try:
        with open(path) as f:
            cfg = yaml.safe_load(f)
    except OSError as exc:
        raise RuntimeError('cannot read --config %s: %s' % (path, exc.strerror or exc))
    except yaml.YAMLError as exc:
        raise RuntimeError('--config %s is not valid YAML: %s' % (path, exc))
    if not isinstance(cfg, dict) or not isinstance(cfg.get('families'), dict) or not cfg['families']:
        raise RuntimeError('--config %s must be a mapping with a non-empty "families" (see %s)'
                           % (path, package_path('config', 'experiments.yaml')))
    rows = _config_rows()
    missing = [row.name for row in rows if row.name not in cfg]
    if missing:
        raise RuntimeError('--config %s has no %s (see %s)' % (path, ', '.join(missing),
                                                              package_path('config', 'experiments.yaml')))
    try:
        cfg.update(check_values(rows, cfg))
    except ParameterError as exc:
        raise RuntimeError('--config %s: %s' % (path, str(exc).lstrip('~')))
    for name, family in cfg['families'].items():
        ranges = family if isinstance(family, dict) else {}
        for key in ('x', 'y', 'yaw'):
            r = ranges.get(key)
            if (not isinstance(r, (list, tuple)) or len(r) != 2 or not all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in r)):
                raise RuntimeError('--config %s: family %r needs %s: [low, high], 2 finite numbers, got %r'
                                   % (path, name, key, r))
    return cfg


def prepare_out(out_dir):
    """Create --out and its logs folder; RuntimeError when it cannot be used."""
    from laser_node.files import check_writable
    problem = check_writable(os.path.join(out_dir, 'logs', 'x'))
    if problem is None:
        try:
            os.makedirs(os.path.join(out_dir, 'logs'), exist_ok=True)
        except OSError as exc:
            problem = exc.strerror or str(exc)
    if problem:
        raise RuntimeError('cannot use --out %s: %s; choose a folder you can write' % (out_dir, problem))


def run(args):
    out_dir = os.path.abspath(os.path.expanduser(args.out))
    logs = os.path.join(out_dir, 'logs')
    from laser_node.sim.world import WorldFileError, load_world, resolve_world_file
    try:
        if args.replay and not os.path.isfile(args.replay):
            raise RuntimeError('--replay %s: no such bag file (record one with rosbag record %s during a run)'
                               % (args.replay, ' '.join(REPLAY_TOPICS)))
        cfg = load_config(args.config or package_path('config', 'experiments.yaml'))
        worlds = package_path('config', 'worlds')
        world_file = os.path.abspath(os.path.expanduser(args.world or os.path.join(worlds, 'thesis_dock.yaml')))
        if not os.path.exists(world_file):
            # a name, as the simulator takes it: config/worlds/NAME
            world_file = resolve_world_file(args.world, worlds) if os.path.exists(
                resolve_world_file(args.world, worlds)) else world_file
        try:
            world = load_world(world_file)
        except WorldFileError as exc:
            raise RuntimeError('--world: %s (a path, or one of the shipped worlds: %s)'
                               % (exc, ', '.join(sorted(os.listdir(worlds)))))
        prepare_out(out_dir)
    except RuntimeError as exc:
        return refuse(str(exc))
    csv_path = os.path.join(out_dir, 'trials.csv')
    if args.replay:
        return replay(args, out_dir, world)
    if os.path.exists(csv_path) and not args.resume and not args.demo:
        return refuse('%s holds an earlier run: add --resume to continue it, or choose another --out'
                      % csv_path)
    families = [f for f in args.families.split(',') if f]
    unknown = [f for f in families if f not in cfg['families']]
    if unknown:
        return refuse('unknown families %s (known: %s)' % (unknown, ', '.join(cfg['families'])))
    trials_per_family = args.trials or cfg['trials']
    seed = cfg['seed'] if args.seed is None else args.seed
    profiles = ['precise', 'thesis'] if args.compare else [args.profile]
    if args.demo:
        families, trials_per_family, profiles = ['far'], 1, [args.profile]

    processes = Processes(logs)
    try:
        uri = os.environ.setdefault('ROS_MASTER_URI', 'http://localhost:11311')
        if not master_running(uri):
            port = urlparse(uri).port or 11311
            print('experiments: no ROS master at %s, starting one' % uri)
            processes.start('roscore', ['roscore', '-p', str(port)])
            deadline = time.time() + 30
            while not master_running(uri):
                if time.time() > deadline:
                    return refuse('could not start roscore: see %s' % os.path.join(logs, 'roscore.log'))
                time.sleep(0.2)
        subprocess.check_call(['rosparam', 'set', '/use_sim_time', 'true'])
        goal_file = os.path.join(out_dir, 'goal.yaml')
        transform_file = os.path.join(out_dir, 'transform.txt')
        reference_file = os.path.join(out_dir, 'reference.pcd')
        resume_calibration = args.resume and all(os.path.exists(p) for p in
                                                 (goal_file, transform_file, reference_file))
        processes.start('simulator', [
            'roslaunch', 'laser_node', 'simulator.launch', 'world:=' + world_file, 'publish_clock:=true',
            'speed_factor:=%g' % args.speed_factor, 'seed:=%d' % seed,  # the same robot when resumed
            'initial_pose:=[%r, %r, %r]' % tuple(world.goal)])
        harness = Harness(out_dir, processes)
        harness.wait_ground_truth()
        robot = harness.rospy.get_param('/simulator/true', {})
        if resume_calibration:
            with open(goal_file) as f:
                goal = tuple(yaml.safe_load(f)['goal'])
            print('experiments: resuming with the calibration in %s' % out_dir)
        else:
            harness.place(world.goal)
            print('experiments: calibrating at the goal (%d cycles of %d scan pairs)...'
                  % (cfg['calibration_cycles'], cfg['calibration_scans_per_cycle']))
            goal = harness.calibrate(transform_file, reference_file, cfg['calibration_cycles'],
                                     ['_scans_per_cycle:=%d' % cfg['calibration_scans_per_cycle'],
                                      '_max_sigma_yaw:=%r' % float(cfg['calibration_max_sigma_yaw'])])
            evaluation.atomic_write(goal_file, lambda tmp: open(tmp, 'w').write(
                yaml.safe_dump({'goal': [float(v) for v in goal], 'world': world_file})))
            harness.save_calibration_clouds(os.path.join(out_dir, 'calibration_clouds.npz'))
        plan = evaluation.start_poses({f: cfg['families'][f] for f in families}, goal, trials_per_family, seed)
        done = {t.key: t for t in evaluation.read_csv(csv_path)} if args.resume else {}
        trials = list(done.values())
        total = len(profiles) * sum(len(v) for v in plan.values())
        count = len(done)
        last = ''
        for profile in profiles:
            for family, poses in plan.items():
                for index, pose in enumerate(poses):
                    if (profile, family, index) in done:
                        continue
                    count += 1
                    progress(count, total, profile, family, index, last)
                    trial = evaluation.Trial(profile, family, index, *pose)
                    snap = family == 'far' and index == 0
                    harness.snapshots_wanted(goal if snap else None)
                    samples = harness.dock(trial, goal, transform_file, reference_file, cfg['trial_timeout'])
                    trials.append(trial)
                    evaluation.write_csv(csv_path, trials)
                    save_trajectory(out_dir, trial, samples)
                    if snap:
                        harness.save_snapshots(os.path.join(out_dir, 'alignment_%s.npz' % profile))
                    last = '%s %.2f mm %.2f deg' % (trial.result, trial.position_error_mm,
                                                     trial.heading_error_deg)
        progress(count, total, '', '', -1, last)
        print()
        write_report(out_dir, world, goal, trials, plan, demo=args.demo, robot=robot)
        return 0 if all(t.result == 'docked' for t in trials) else 1
    except RuntimeError as exc:
        return refuse(str(exc))
    finally:
        processes.stop_all()


def progress(count, total, profile, family, index, last):
    width = 30
    filled = int(width * (count - (0 if index < 0 else 1)) / max(1, total))
    what = 'trial %d of %d: %s %s #%d' % (count, total, profile, family, index) if index >= 0 else 'all %d done' % total
    sys.stdout.write('\r[%s%s] %s | last: %s   ' % ('#' * filled, '.' * (width - filled), what, last or '-'))
    sys.stdout.flush()


def save_trajectory(out_dir, trial, samples):
    folder = os.path.join(out_dir, 'trajectories')
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, '%s_%s_%02d.csv' % (trial.profile, trial.family, trial.index))
    import numpy as np
    evaluation.atomic_write(path, lambda tmp: np.savetxt(tmp, np.asarray(samples or np.zeros((0, 4))),
                                                          delimiter=',', header='t,x,y,yaw', fmt='%.6f'))


def load_trajectory(out_dir, trial):
    import numpy as np
    path = os.path.join(out_dir, 'trajectories', '%s_%s_%02d.csv' % (trial.profile, trial.family, trial.index))
    if not os.path.exists(path):
        return []
    data = np.loadtxt(path, delimiter=',', ndmin=2)
    return [tuple(row) for row in data]


def write_report(out_dir, world, goal, trials, plan, demo=False, robot=None):
    import numpy as np
    from laser_node import figures
    figs = []
    if demo:
        t = trials[-1]
        figures.trajectory(os.path.join(out_dir, 'demo_trajectory.png'), world.segments, world.labels, goal,
                           load_trajectory(out_dir, t), (t.final_x, t.final_y, t.final_yaw),
                           'Docking from %.2f m: %s, %.1f mm, %.2f deg, %.1f s' % (
                               math.hypot(*relative_se2(goal, (t.start_x, t.start_y, t.start_yaw))[:2]),
                               t.result, t.position_error_mm, t.heading_error_deg, t.time_s))
        figs.append(('Demo docking: trajectory and final pose', 'demo_trajectory.png'))
    else:
        figures.start_poses(os.path.join(out_dir, 'start_poses.png'), world.segments, world.labels, goal, plan)
        figs.append(('Start poses of each family (figs. 5.4-5.7)', 'start_poses.png'))
        figures.final_positions(os.path.join(out_dir, 'final_positions.png'), trials, goal)
        figs.append(('Final positions around the goal, mm (figs. 6.4-6.8)', 'final_positions.png'))
    clouds = os.path.join(out_dir, 'calibration_clouds.npz')
    if os.path.exists(clouds) and not demo:
        c = np.load(clouds)
        figures.calibration_clouds(os.path.join(out_dir, 'calibration_clouds.png'), c['left'], c['right'],
                                   c['reference'])
        figs.append(('Calibration clouds: left, right and the reference (fig. 6.2)', 'calibration_clouds.png'))
    for name in sorted(os.listdir(out_dir)):
        if name.startswith('alignment_') and name.endswith('.npz') and not demo:
            snaps = np.load(os.path.join(out_dir, name), allow_pickle=False)
            titles = [str(x) for x in snaps['titles']]
            shots = [(titles[i], snaps['live_%d' % i], snaps['aligned_%d' % i]) for i in range(len(titles))]
            png = name.replace('.npz', '.png')
            figures.alignment_snapshots(os.path.join(out_dir, png), shots)
            figs.append(('Reference aligned on the live cloud, far / mid-way / near, profile %s (fig. 6.3)'
                         % name[len('alignment_'):-4], png))
    text = evaluation.markdown_report(trials, goal, figs, robot=robot)
    evaluation.atomic_write(os.path.join(out_dir, 'report.md'), lambda tmp: open(tmp, 'w').write(text))
    summary = evaluation.summary(trials)
    for (profile, family), row in sorted(summary.items()):
        if family == 'all' or demo:
            print('experiments: %s %s: %d/%d docked, mean %.2f mm, max %.2f mm, max heading %.3f deg, '
                  'median time %.1f s' % (profile, family, row['docked'], row['n'], row['mean_mm'],
                                          row['max_mm'], row['max_heading_deg'], row['median_time_s']))
    print('experiments: report %s' % os.path.join(out_dir, 'report.md'))


def replay(args, out_dir, world):
    """The same table from a recording of a run (ground truth, controller state, trial markers)."""
    import rosbag
    goal_file = os.path.join(out_dir, 'goal.yaml')
    if not os.path.exists(goal_file):
        return refuse('%s is missing: the replay needs the goal pose measured at calibration; give as --out '
                      'the folder of the recorded run' % goal_file)
    with open(goal_file) as f:
        goal = tuple(yaml.safe_load(f)['goal'])
    trials, current, states = [], None, []
    recent = collections.deque()  # (stamp, pose) of the last FINAL_WINDOW of ground truth
    # The simulator's time, from the ground truth's stamps: the bag's own times are wall
    # time when rosbag record started before the run set /use_sim_time.
    now = None
    try:
        bag = rosbag.Bag(args.replay)
    except (OSError, rosbag.ROSBagException) as exc:
        return refuse('cannot read %s: %s' % (args.replay, exc))
    with bag:
        for topic, msg, t in bag.read_messages(topics=list(REPLAY_TOPICS)):
            if topic == '/ground_truth/pose':
                q = msg.pose.orientation
                gt = (msg.pose.position.x, msg.pose.position.y,
                      quaternion_yaw(q))
                now = msg.header.stamp.to_sec()
                recent.append((now, gt))
                while recent[0][0] < now - FINAL_WINDOW:
                    recent.popleft()
                if current is not None and current[1] is None:
                    current[1] = gt
            elif now is None:
                continue  # before the simulator ran: no trial yet
            elif topic == '/controller/state':
                states.append((now, msg.data))
            else:
                words = msg.data.split()
                if words[3] == 'start':
                    current, states = [words[:3], None, now], []
                elif current is not None and current[1] is not None:
                    profile, family, index = current[0]
                    start = current[1]
                    final = average_pose([pose for _, pose in recent])
                    trial = evaluation.Trial(profile, family, int(index), *start)
                    trial.final_x, trial.final_y, trial.final_yaw = final
                    (trial.error_x_mm, trial.error_y_mm, trial.position_error_mm,
                     trial.heading_error_deg) = evaluation.final_error(goal, final)
                    end = next((s_t for s_t, s in states if s in ('docked', 'failed')), now)
                    trial.time_s = end - docking_began(states, current[2])
                    trial.phases = phase_durations(states, end)
                    trial.result = ' '.join(words[4:])
                    trials.append(trial)
                    current = None
    if not trials:
        return refuse('%s holds no complete trial (record %s during a run)' % (args.replay, ' '.join(REPLAY_TOPICS)))
    evaluation.write_csv(os.path.join(out_dir, 'replayed_trials.csv'), trials)
    text = evaluation.markdown_report(trials, goal, [], title='laser_node docking experiments (replayed)')
    evaluation.atomic_write(os.path.join(out_dir, 'replayed_report.md'), lambda tmp: open(tmp, 'w').write(text))
    print('experiments: %d trials replayed, report %s' % (len(trials), os.path.join(out_dir, 'replayed_report.md')))
    return 0


def main(argv=None):
    args = parse(sys.argv[1:] if argv is None else argv)
    sys.exit(run(args))
