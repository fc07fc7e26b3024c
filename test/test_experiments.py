"""`rosrun laser_node experiments` end to end: a real run in the simulator, resume, replay, refusals.

One recorded run (near and far, one trial each) on a private ROS master is
shared by the tests that read its folder; the resume test works on a copy of
that folder with a master the runner starts itself. Every process that was
given one of these masters' URI is gone when its run is over.
"""
import csv
import math
import os
import re
import shutil
import signal
import socket
import statistics
import struct
import subprocess
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from laser_node_ros import harness
from laser_node_ros.harness import master_running, wait_for, wait_until
from rostest_util import PACKAGE_ROOT, ros_env

pytestmark = pytest.mark.ros  # conftest.py: the test tiers

RECORDED_TOPICS = ['/ground_truth/pose', '/controller/state', '/experiments/trial']
RUN_TIMEOUT = 300.0      # [s] wall; a trial times out after 150 s of ROS time at factor 2
FIGURE_COLOURS = {       # colours the data of each figure is drawn in (figures.py)
    'start_poses.png': {'near': (31, 119, 180), 'far': (255, 127, 14)},
    'final_positions.png': {'near': (31, 119, 180), 'far': (255, 127, 14)},
    'calibration_clouds.png': {'left cloud': (31, 119, 180), 'right cloud': (214, 39, 40)},
    'alignment_precise.png': {'live cloud': (127, 127, 127), 'aligned reference': (214, 39, 40)},
}
_ports_taken = {11311, 11420}


def free_port():
    for port in range(11450, 11500):
        if port in _ports_taken:
            continue
        with socket.socket() as s:
            try:
                s.bind(('localhost', port))
            except OSError:
                continue
        _ports_taken.add(port)
        return port
    raise RuntimeError('no free port in 11450-11499 for a private ROS master')


def processes_of(uri):
    """Pids of the processes started with ROS_MASTER_URI=uri (the runner's children inherit it)."""
    wanted = ('ROS_MASTER_URI=' + uri).encode()
    pids = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open('/proc/%s/environ' % entry, 'rb') as f:
                if wanted in f.read().split(b'\0'):
                    pids.append(int(entry))
        except OSError:
            pass
    return pids


def kill_leftovers(uri):
    for sig in (signal.SIGINT, signal.SIGKILL):
        for pid in processes_of(uri):
            try:
                os.kill(pid, sig)
            except OSError:
                pass
        wait_until(lambda: not processes_of(uri), 10.0, period=0.2)


def stop_group(proc, timeout=20.0):
    harness.stop_group(proc, timeout)


def env_for(base, uri):
    return ros_env({'ROS_MASTER_URI': uri, 'ROS_HOME': str(base / 'ros_home'),
                    'ROS_LOG_DIR': str(base / 'ros_log')})


def experiments(args, env, timeout=RUN_TIMEOUT):
    return subprocess.run(['rosrun', 'laser_node', 'experiments'] + [str(a) for a in args], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                          universal_newlines=True, timeout=timeout)


def short_calibration_config(base):
    """config/experiments.yaml with 3 calibration cycles, written into `base`: these runs check what a run
    writes and that it docks, not the calibration's precision (test_calibration_core.py does)."""
    with open(str(PACKAGE_ROOT / 'config' / 'experiments.yaml')) as f:
        config = yaml.safe_load(f)
    config['calibration_cycles'] = 3
    path = base / 'experiments.yaml'
    path.write_text(yaml.safe_dump(config))
    return path


def describe(proc):
    return 'exit %d\n--- stdout ---\n%s\n--- stderr ---\n%s' % (
        proc.returncode, proc.stdout[-4000:], proc.stderr[-4000:])


def read_rows(path):
    with open(str(path), newline='') as f:
        return list(csv.DictReader(f))


def key(row):
    return row['profile'], row['family'], int(row['index'])


def close_to_printed(printed, value):
    """`printed` is `value` rounded to as many decimals as it shows."""
    decimals = len(printed.split('.')[1]) if '.' in printed else 0
    return abs(float(printed) - value) <= 0.5 * 10 ** -decimals + 1e-9


def report_tables(text):
    """{'summary': [cells...], family: [cells...]} from report.md's markdown tables."""
    tables, current = {}, None
    for line in text.splitlines():
        heading = re.match(r'## (?:Summary|Table 6\.\d analogue: family (\w+))$', line)
        if heading:
            current = heading.group(1) or 'summary'
            tables[current] = []
        elif line.startswith('## '):
            current = None
        elif current and line.startswith('|') and not line.startswith('|---'):
            cells = [c.strip() for c in line.strip().strip('|').split('|')]
            if cells[0] != 'profile':
                tables[current].append(cells)
    return tables


@pytest.fixture(scope='module')
def recorded_run(tmp_path_factory):
    """A run of near and far on a master of ours, recorded with rosbag from before the first trial."""
    base = tmp_path_factory.mktemp('experiments')
    out, bag = base / 'out', base / 'run.bag'
    uri = 'http://localhost:%d' % free_port()
    env = env_for(base, uri)
    started = time.time()
    children = []

    def start(name, cmd):
        log = open(str(base / (name + '.log')), 'wb')
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        children.append(proc)
        return proc

    try:
        roscore = start('roscore', ['roscore', '-p', uri.rsplit(':', 1)[1]])
        wait_for(lambda: master_running(uri) or roscore.poll() is not None, 30.0, 'roscore on ' + uri, period=0.2)
        assert master_running(uri), 'roscore did not come up on %s: %s' % (uri, (base / 'roscore.log').read_text())
        recorder = start('rosbag', ['rosbag', 'record', '-O', str(bag)] + RECORDED_TOPICS)
        import rosgraph
        master = rosgraph.Master('/test_experiments', master_uri=uri)

        def recording():
            return set(RECORDED_TOPICS) <= {topic for topic, _ in master.getSystemState()[1]}

        wait_for(lambda: recording() or recorder.poll() is not None, 30.0, 'rosbag record to subscribe', period=0.2)
        assert recording(), 'rosbag record did not subscribe: %s' % (base / 'rosbag.log').read_text()
        proc = experiments(['--trials', 1, '--families', 'near,far', '--out', out, '--speed-factor', 2,
                            '--config', short_calibration_config(base)], env)
        stop_group(recorder)
        stop_group(roscore)
        leftovers = processes_of(uri)
        yield SimpleNamespace(out=out, bag=bag, proc=proc, uri=uri, env=env, leftovers=leftovers,
                              wall_s=time.time() - started)
    finally:
        for child in reversed(children):
            stop_group(child)
        kill_leftovers(uri)


@pytest.mark.slow
def test_run_docks_both_families_and_the_report_agrees_with_the_csv(recorded_run):
    run = recorded_run
    assert run.proc.returncode == 0, describe(run.proc)
    assert not run.leftovers, 'processes of %s still running after the run: %s' % (run.uri, run.leftovers)
    rows = read_rows(run.out / 'trials.csv')
    assert sorted(key(r) for r in rows) == [('precise', 'far', 0), ('precise', 'near', 0)], rows
    with open(str(run.out / 'goal.yaml')) as f:
        gx, gy, gyaw = yaml.safe_load(f)['goal']
    with open(str(PACKAGE_ROOT / 'config' / 'experiments.yaml')) as f:
        families = yaml.safe_load(f)['families']
    for r in rows:
        assert r['result'] == 'docked', r
        assert float(r['position_error_mm']) < 10.0, r
        # the start was drawn from the family's ranges, in the goal frame
        c, s = math.cos(gyaw), math.sin(gyaw)
        sx, sy = float(r['start_x']) - gx, float(r['start_y']) - gy
        start = (c * sx + s * sy, -s * sx + c * sy,
                 math.remainder(float(r['start_yaw']) - gyaw, 2 * math.pi))
        for value, axis in zip(start, ('x', 'y', 'yaw')):
            low, high = families[r['family']][axis]
            assert low - 1e-9 <= value <= high + 1e-9, (r['family'], axis, value)
        # the errors are the final ground-truth pose in the goal frame
        fx, fy = float(r['final_x']) - gx, float(r['final_y']) - gy
        dx, dy = (c * fx + s * fy) * 1e3, (-s * fx + c * fy) * 1e3
        assert abs(dx - float(r['error_x_mm'])) < 1e-6 and abs(dy - float(r['error_y_mm'])) < 1e-6, r
        assert abs(math.hypot(dx, dy) - float(r['position_error_mm'])) < 1e-6, r
        heading = math.degrees(math.remainder(float(r['final_yaw']) - gyaw, 2 * math.pi))
        assert abs(heading - float(r['heading_error_deg'])) < 1e-6, r
        assert 0.0 < float(r['time_s']) < 150.0 and 'docked' in r['phases'], r
        # the trajectory goes from the start to the final pose
        traj = np.loadtxt(str(run.out / 'trajectories' / ('precise_%s_00.csv' % r['family'])),
                          delimiter=',', ndmin=2)
        assert len(traj) > 50, len(traj)
        assert math.hypot(traj[0, 1] - float(r['start_x']), traj[0, 2] - float(r['start_y'])) < 0.01
        assert math.hypot(traj[-1, 1] - float(r['final_x']), traj[-1, 2] - float(r['final_y'])) < 0.003

    tables = report_tables((run.out / 'report.md').read_text())
    summary = {(cells[0], cells[1]): cells for cells in tables['summary']}
    assert set(summary) == {('precise', 'near'), ('precise', 'far'), ('precise', 'all')}, summary
    for (profile, family), cells in summary.items():
        group = [r for r in rows if r['profile'] == profile and family in (r['family'], 'all')]
        docked = [r for r in group if r['result'] == 'docked']
        errors = [float(r['position_error_mm']) for r in docked]
        assert cells[2:4] == [str(len(group)), str(len(docked))], cells
        expected = [sum(errors) / len(errors), max(errors),
                    max(abs(float(r['heading_error_deg'])) for r in docked),
                    statistics.median(float(r['time_s']) for r in docked)]
        for printed, value, what in zip(cells[4:8], expected, ('mean', 'max', 'max heading', 'median time')):
            assert close_to_printed(printed, value), '%s %s: %s printed %s, the CSV gives %r' % (
                profile, family, what, printed, value)
    for r in rows:
        trial_rows = [cells for cells in tables[r['family']] if cells[:2] == [r['profile'], r['index']]]
        assert len(trial_rows) == 1, (r['family'], tables[r['family']])
        cells = trial_rows[0]
        start = [c.strip() for c in cells[2].split(',')]
        expected = [(start[0], float(r['start_x'])), (start[1], float(r['start_y'])),
                    (start[2], math.degrees(float(r['start_yaw'])))] + \
            [(cells[i], float(r[name])) for i, name in enumerate(
                ('error_x_mm', 'error_y_mm', 'position_error_mm', 'heading_error_deg', 'time_s'), start=3)]
        for printed, value in expected:
            assert close_to_printed(printed, value), (r['family'], cells, printed, value)
        assert cells[8] == r['result']


def check_png(path, colours):
    data = path.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n', '%s is not a PNG' % path.name
    length, kind, width, height = struct.unpack('>I4sII', data[8:24])
    assert kind == b'IHDR' and length == 13, path.name
    assert width > 100 and height > 100, (path.name, width, height)
    import matplotlib.image
    image = matplotlib.image.imread(str(path))
    assert image.shape[:2] == (height, width), path.name
    rgb = np.round(np.asarray(image)[..., :3] * 255).astype(int).reshape(-1, 3)
    assert np.ptp(rgb, axis=0).max() > 0, '%s is one flat colour' % path.name
    values, counts = np.unique(rgb, axis=0, return_counts=True)
    background = values[counts.argmax()]
    drawn = (np.abs(rgb - background).max(axis=1) > 40).mean()
    assert drawn > 0.02, '%s: only %.1f %% of the pixels differ from the background' % (path.name, 100 * drawn)
    for what, colour in colours.items():
        n = int((np.abs(rgb - np.array(colour)).max(axis=1) < 40).sum())
        assert n >= 30, '%s shows no %s (%d pixels of %s)' % (path.name, what, n, colour)


@pytest.mark.slow
def test_every_figure_of_the_report_is_a_png_showing_data(recorded_run):
    run = recorded_run
    assert run.proc.returncode == 0, describe(run.proc)
    names = re.findall(r'!\[[^\]]*\]\(([^)]+)\)', (run.out / 'report.md').read_text())
    assert {'start_poses.png', 'final_positions.png', 'calibration_clouds.png',
            'alignment_precise.png'} <= set(names), names
    for name in names:
        path = run.out / name
        assert path.is_file(), 'report.md names %s, which is missing' % name
        check_png(path, FIGURE_COLOURS.get(name, {}))


@pytest.mark.slow
def test_replay_of_the_recording_makes_the_same_table(recorded_run):
    run = recorded_run
    assert run.proc.returncode == 0, describe(run.proc)
    assert run.bag.is_file(), 'rosbag record left no %s' % run.bag
    live_csv = (run.out / 'trials.csv').read_bytes()
    proc = experiments(['--replay', run.bag, '--out', run.out], run.env, timeout=120)
    assert proc.returncode == 0, describe(proc)
    assert (run.out / 'trials.csv').read_bytes() == live_csv
    live = {key(r): r for r in read_rows(run.out / 'trials.csv')}
    replayed = {key(r): r for r in read_rows(run.out / 'replayed_trials.csv')}
    assert set(replayed) == set(live), (sorted(replayed), sorted(live))
    for k, r in replayed.items():
        assert r['result'] == live[k]['result'], (k, r['result'], live[k]['result'])
        for name in ('error_x_mm', 'error_y_mm', 'position_error_mm'):
            assert abs(float(r[name]) - float(live[k][name])) < 0.3, (k, name, r[name], live[k][name])
        assert abs(float(r['heading_error_deg']) - float(live[k]['heading_error_deg'])) < 0.02, k
        # ROS time from the pipeline's start to docked, whichever clock the recorder ran on
        assert abs(float(r['time_s']) - float(live[k]['time_s'])) < 0.5, (k, r['time_s'], live[k]['time_s'])
    assert (run.out / 'replayed_report.md').is_file()


@pytest.mark.slow
def test_an_existing_folder_is_refused_without_resume(recorded_run):
    run = recorded_run
    assert run.proc.returncode == 0, describe(run.proc)
    csv_path = run.out / 'trials.csv'
    before, mtime = csv_path.read_bytes(), csv_path.stat().st_mtime_ns
    proc = experiments(['--trials', 1, '--families', 'near,far', '--out', run.out], run.env, timeout=60)
    assert proc.returncode == 2, describe(proc)
    assert '--resume' in proc.stderr, proc.stderr
    assert csv_path.read_bytes() == before and csv_path.stat().st_mtime_ns == mtime


@pytest.mark.slow
def test_resume_adds_only_the_missing_family(recorded_run, tmp_path):
    run = recorded_run
    assert run.proc.returncode == 0, describe(run.proc)
    out = tmp_path / 'out'
    shutil.copytree(str(run.out), str(out), ignore=shutil.ignore_patterns('replayed_*'))
    before = (out / 'trials.csv').read_text().splitlines()
    calibration = {name: (out / name).read_bytes() for name in ('goal.yaml', 'transform.txt', 'reference.pcd')}
    uri = 'http://localhost:%d' % free_port()
    assert not master_running(uri)
    try:
        # no master on this port: the runner starts its own and must stop everything it started
        # at the recommended speed factor: the trial's outcome is checked here, not its timing (replay's)
        proc = experiments(['--resume', '--trials', 1, '--families', 'near,far,left', '--out', out,
                            '--speed-factor', 3, '--config', short_calibration_config(tmp_path)],
                           env_for(tmp_path, uri))
        leftovers = processes_of(uri)
    finally:
        kill_leftovers(uri)
    assert proc.returncode == 0, describe(proc)
    assert not leftovers, 'processes of %s still running after the run: %s' % (uri, leftovers)
    assert 'trial 1 of 3' not in proc.stdout and 'trial 3 of 3: precise left #0' in proc.stdout, proc.stdout
    after = (out / 'trials.csv').read_text().splitlines()
    assert len(after) == 4, after
    assert after[:3] == before, 'the trials already done changed:\n%s\n%s' % ('\n'.join(before), '\n'.join(after))
    left = read_rows(out / 'trials.csv')[2]
    assert key(left) == ('precise', 'left', 0) and left['result'] == 'docked', left
    assert float(left['position_error_mm']) < 10.0, left
    for name, data in calibration.items():
        assert (out / name).read_bytes() == data, '%s changed on resume: it should not calibrate again' % name
    tables = report_tables((out / 'report.md').read_text())
    assert [cells[:4] for cells in tables['summary'] if cells[1] == 'all'] == [['precise', 'all', '3', '3']]
    assert len(tables['left']) == 1


def test_unknown_families_are_refused_naming_the_known_ones(tmp_path):
    uri = 'http://localhost:%d' % free_port()
    proc = experiments(['--families', 'near,bogus', '--out', tmp_path / 'out'], env_for(tmp_path, uri),
                       timeout=60)
    assert proc.returncode == 2, describe(proc)
    assert 'bogus' in proc.stderr and all(f in proc.stderr for f in ('near', 'far', 'left', 'right')), proc.stderr
    assert not (tmp_path / 'out' / 'trials.csv').exists()
    assert not master_running(uri) and not processes_of(uri)
