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

Topics used (by laser_node_ros.harness): simulator/set_pose (geometry_msgs/Pose2D,
published), ground_truth/pose (geometry_msgs/PoseStamped), controller/state
(std_msgs/String), odom (nav_msgs/Odometry), laser_left/scan and laser_right/scan
(sensor_msgs/LaserScan), experiments/trial (std_msgs/String, published:
'profile family index start|end' markers for a recording).
"""
import argparse
import math
import os
import subprocess
import sys
from urllib.parse import urlparse

import yaml

from laser_node import evaluation
from laser_node.sim.clock import RECOMMENDED_SPEED_FACTOR
from laser_node_ros.experiments_replay import REPLAY_TOPICS, replay
from laser_node_ros.experiments_report import save_trajectory, write_report
from laser_node_ros.harness import Harness, Processes, master_running, package_path, wait_until


def parse(argv):
    parser = argparse.ArgumentParser(prog='rosrun laser_node experiments', description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, help='trials per family (default: config/experiments.yaml)')
    parser.add_argument('--families', default='near,far,left,right')
    parser.add_argument('--profile', default='precise', choices=('precise', 'thesis'))
    parser.add_argument('--compare', action='store_true', help='run both profiles, one report')
    parser.add_argument('--out', default='laser_node_experiments', help='output folder')
    parser.add_argument('--seed', type=int)
    parser.add_argument('--resume', action='store_true', help='keep the trials already in --out')
    parser.add_argument('--speed-factor', type=float, default=RECOMMENDED_SPEED_FACTOR,
                        help='simulated seconds per wall second (the simulator publishes /clock; default '
                             '%(default)g, the recommended one: laser_node.sim.clock)')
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
        try:
            return replay(args.replay, out_dir)
        except RuntimeError as exc:
            return refuse(str(exc))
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
            if not wait_until(lambda: master_running(uri), 30.0, period=0.2):
                return refuse('could not start roscore: see %s' % os.path.join(logs, 'roscore.log'))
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
                                     ['_scans_per_cycle:=%d' % cfg['calibration_scans_per_cycle']])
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


def main(argv=None):
    args = parse(sys.argv[1:] if argv is None else argv)
    sys.exit(run(args))
