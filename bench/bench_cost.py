#!/usr/bin/env python3
"""Cost of the pipeline with the industrial robot's four scanners: latency, CPU share, the ICP against its peers.

    ./run.sh shell /usr/bin/python3 bench/bench_cost.py [--seconds 30] [--trials 20] [--reps 5]

Workload: the simulator's industrial robot (config/simulator_industrial.yaml:
four SICK S300-class scanners, 541 beams at 25 Hz each, not synchronised, a
2.0 x 1.0 m base) in worlds/industrial_hall.yaml, mounted as told (the
calibration is not what is measured). A reference is taught at the goal
(laser_node.docks.Teacher.of_scanners, 3.0 m radius, 40 scans per scanner),
the aligner runs config/aligner.yaml under the 'industrial' profile, the
combiner config/scan_combiner_industrial.yaml (motion compensation on).

1. Real time (`--seconds`): the omnidirectional robot drives to and fro
   (up to 0.1 m/s along, 0.05 m/s across, 0.05 rad/s, an 8 s period)
   about a start 0.6 m out and 0.3 m beside the goal, turned 0.2 rad. The simulator's outputs are fed, at
   the wall-clock time they are due, to the package's core as the nodes run
   it: the scan_combiner (grouping, motion compensation, merge, the
   PointCloud2 it publishes), the aligner (the PointCloud2 read back, the
   tracking ICP and its refinement, the Target) and the controller (a Dock
   session: odometry, Targets, the obstacle check, its step at 50 Hz; a
   session that ends is replaced). Latency: cloud in to Target out, per
   cloud, wall time. CPU share: the package's CPU time (process time summed
   over its calls only; the simulator and this loop are left out) over the
   wall time of the run, in % of one core. Not counted: rospy's
   (de)serialisation and transport, which the nodes add.
2. The ICP's warm frame against bench/bench_icp.py's peers (its timing and
   peers, its CONFIG, its four cases) on the same four-scanner clouds:
   `--trials` live clouds per case from robot poses within 0.3 m / 10 deg of
   the goal, onto the taught reference, each timed `--reps` times.

The machine is shared: its load average is reported with the figures, and
the ICP ratios are against the peer measured in the same run. Writes
bench/results_cost.md and prints it.
"""
import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / 'src'))

import bench_icp  # noqa: E402  (its trials format, peers, timing and summary)
from laser_node import cloud, docking, geometry, pipeline  # noqa: E402
from laser_node.controller import Target  # noqa: E402
from laser_node.sim import Simulation, load_world, loop  # noqa: E402
from laser_node.sim.messages import laser_scan  # noqa: E402
from laser_node.sim.simulation import OdomOutput, ScanOutput  # noqa: E402

TEACH = {'teach/reference_radius': 3.0, 'teach/self_filter_radius': 1.15}   # the industrial robot's Teach
TEACH_SCANS = 40
TARGETS = {'p99_ms': 10.0, 'cpu_percent': 60.0, 'warm_ratio': 0.5}
CONTROL_RATE = 50.0   # [Hz] the controller's loop (config/controller.yaml ~rate)
COMBINER = {}          # over config/scan_combiner_industrial.yaml (--crop-radius)
MOTION_PERIOD = 8.0   # [s] of the robot's back-and-forth: within ~0.15 m and 4 deg of where it starts


def industrial_sim(pose=None, seed=4):
    world = load_world(os.path.join(pipeline.config_dir(), 'worlds', 'industrial_hall.yaml'))
    overrides = dict(pipeline.read_config('simulator_industrial.yaml'), seed=seed, exact=True,
                     initial_pose=list(pose or world.goal))
    del overrides['world_file']
    return Simulation(world, overrides)


def teach(sim):
    """The reference taught where `sim`'s robot stands (base_footprint points)."""
    teacher = pipeline.make_teacher(pipeline.node_values('controller', TEACH), None, loop.combiner_values(sim))
    while teacher.scans < TEACH_SCANS:
        batches = {s.name: [] for s in sim.scanners}
        for o in sim.advance_to(sim.time + 0.4):
            if isinstance(o, ScanOutput):
                batches[o.scanner.name].append(laser_scan(o.scanner, loop._stamp(o.stamp), o.ranges))
        teacher.add(*[batches[name] for name in teacher.names])
    reference, problem = teacher.reference()
    if problem:
        raise SystemExit('Teach refused: %s' % problem[1])
    return reference


class Meter:
    """Process time [s] summed over the calls it wraps, per part of the package."""

    def __init__(self):
        self.cpu = {'scan_combiner': 0.0, 'aligner': 0.0, 'controller': 0.0}

    def __call__(self, part, fn, *args):
        c0 = time.process_time()
        out = fn(*args)
        self.last = time.process_time() - c0
        self.cpu[part] += self.last
        return out


def real_time(reference, seconds):
    """(latencies [s wall], their CPU [s], {part: CPU [s]}, wall [s], statuses) of `seconds` at real time."""
    world_goal = load_world(os.path.join(pipeline.config_dir(), 'worlds', 'industrial_hall.yaml')).goal
    sim = industrial_sim(geometry.compose_se2(world_goal, (0.6, 0.3, 0.2)), seed=7)
    stream = loop.CloudStream(loop.combiner_values(sim, COMBINER), None)
    aligner = pipeline.make_aligner(pipeline.node_values('aligner', profile='industrial'), reference)
    controller_values = pipeline.node_values('controller')

    def new_session(now):
        return docking.DockingSession(pipeline.make_docking_params(controller_values),
                                      pipeline.make_regulator_params(controller_values), now)

    # The first cloud is searched for (the node does it in a thread): acquired before the clock starts.
    while aligner.searching:
        released = []
        for o in sim.advance_to(sim.time + 0.04):
            if isinstance(o, (ScanOutput, OdomOutput)):
                released += stream.add(o, sim.time)
        for r in released + stream.flush(sim.time):
            points, scanners = stream.combine(r)
            aligner.update(points, r.stamp, set(scanners.tolist()))
    meter, latencies, frame_cpu, statuses = Meter(), [], [], []
    session = new_session(sim.time)
    start_sim, start_wall = sim.time, time.perf_counter()
    dt = 1.0 / CONTROL_RATE
    t = start_sim
    while t - start_sim < seconds:
        t += dt
        phase = 2.0 * math.pi * (t - start_sim) / MOTION_PERIOD
        sim.command(t, 0.1 * math.cos(phase), 0.05 * math.sin(phase), 0.05 * math.cos(phase))
        due = start_wall + (t - start_sim)
        pause = due - time.perf_counter()
        if pause > 0:
            time.sleep(pause)
        released = []
        for o in sim.advance_to(t):
            if isinstance(o, OdomOutput):
                meter('controller', session.add_odom, o.stamp, o.pose)
                meter('scan_combiner', stream.add, o, t)
            elif isinstance(o, ScanOutput):
                released += meter('scan_combiner', stream.add, o, t)
        released += meter('scan_combiner', stream.flush, t)
        for r in released:
            msg = meter('scan_combiner', publish, stream, r)
            cloud_in = time.perf_counter()
            a = meter('aligner', align, aligner, msg, r.stamp)
            latencies.append(time.perf_counter() - cloud_in)
            frame_cpu.append(meter.last)
            statuses.append(a.status)
            target = Target(*a.pose, a.fitness_score if a.good else math.inf, r.stamp)
            meter('controller', session.add_target, target)
            if a.good:
                seen = geometry.transform_points(a.goal_in_robot, aligner.reference)
                meter('controller', session.check_path, cloud.cloud_to_points(msg), seen, r.stamp, t)
        meter('controller', session.step, t)
        if session.done:
            session = new_session(t)
    wall = time.perf_counter() - start_wall
    return latencies, frame_cpu, meter.cpu, wall, statuses


def publish(stream, release):
    """The scan_combiner's output of a group: its merged PointCloud2 (points and scanner field)."""
    import genpy
    from std_msgs.msg import Header
    points, scanners = stream.combine(release)
    return cloud.points_to_cloud(points, Header(stamp=genpy.Time.from_sec(release.stamp), frame_id='base_footprint'),
                                 scanners)


def align(aligner, msg, stamp):
    """The aligner node's work on a cloud: read it, track, the Target's fields."""
    live, scanners = cloud.cloud_to_points(msg), cloud.cloud_scanners(msg)
    return aligner.update(live, stamp, scanners, acquire=False)


def icp_trials(reference, n_trials):
    """bench_icp's trials (its cases' offsets) on four-scanner clouds: {case: [trial]}."""
    world_goal = load_world(os.path.join(pipeline.config_dir(), 'worlds', 'industrial_hall.yaml')).goal
    trials = {}
    for k, (case, _, offset_m, offset_deg) in enumerate(bench_icp.CASES):
        rng = np.random.default_rng(2000 + k)
        trials[case] = []
        for i in range(n_trials):
            r, a = 0.3 * np.sqrt(rng.random()), rng.uniform(-np.pi, np.pi)
            pose = (r * np.cos(a), r * np.sin(a), np.radians(rng.uniform(-10, 10)))   # in the goal's frame
            sim = industrial_sim(geometry.compose_se2(world_goal, pose), seed=100 * k + i)
            stream = loop.CloudStream(loop.combiner_values(sim, COMBINER), None)
            live = None
            while live is None:
                for o in sim.advance_to(sim.time + 0.02):
                    if isinstance(o, (ScanOutput, OdomOutput)):
                        for rel in stream.add(o, sim.time):
                            if sim.time > 0.1:
                                live = stream.combine(rel)[0]
            truth = geometry.invert(geometry.se2_to_matrix(*pose))   # goal frame -> live robot frame
            direction = rng.uniform(-np.pi, np.pi)
            perturb = bench_icp.se2(offset_m * np.cos(direction), offset_m * np.sin(direction),
                                    np.radians(offset_deg) * rng.choice([-1.0, 1.0]))
            trials[case].append(dict(reference=reference, live=live, truth=truth, guess=truth @ perturb,
                                     floor_m=np.array([np.nan]), floor_deg=np.array([np.nan])))
    return trials


def icp_table(results):
    lines = ['| case | method | median us | p99 us | time / ours p2l | time / fastest peer | success |',
             '|---|---|---|---|---|---|---|']
    ratios = {}
    for case, label, *_ in bench_icp.CASES:
        summaries = {name: bench_icp.summarize(rows) for (name, c), rows in results.items() if c == case}
        peers = {n: s for n, s in summaries.items() if not n.startswith('ours')}
        fastest = min(peers, key=lambda n: peers[n]['median_us']) if peers else None
        ours = summaries['ours point_to_line']['median_us']
        if fastest:
            ratios[case] = (ours / peers[fastest]['median_us'], fastest)
        for name, s in summaries.items():
            versus = '%.2f' % (s['median_us'] / peers[fastest]['median_us']) if fastest else '-'
            lines.append('| (%s) %s | %s | %.0f | %.0f | %.2f | %s | %.0f %% |' % (
                case, label, name, s['median_us'], s['p99_us'], s['median_us'] / ours, versus, 100 * s['success']))
    return lines, ratios


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=30.0)
    ap.add_argument('--trials', type=int, default=20)
    ap.add_argument('--reps', type=int, default=5)
    ap.add_argument('--crop-radius', type=float, help="[m] the combiner's crop_radius (default its YAML's 4 m; "
                    '30 keeps every beam: the worst case)')
    ap.add_argument('--out', default=str(HERE / 'results_cost.md'))
    args = ap.parse_args()
    if args.crop_radius:
        COMBINER['crop_radius'] = args.crop_radius
    load_start = os.getloadavg()
    reference = teach(industrial_sim())
    latencies, frame_cpu, cpu, wall, statuses = real_time(reference, args.seconds)
    load_real_time = os.getloadavg()
    trials = icp_trials(reference, args.trials)
    results, prepared = bench_icp.run_ours(trials, args.reps)
    peer_results, notes = bench_icp.peers_in_venv(trials, prepared, args.reps)
    results.update(peer_results)
    load_end = os.getloadavg()

    ms = np.array(latencies) * 1e3
    p50, p99 = np.percentile(ms, 50), np.percentile(ms, 99)
    cpu_ms = np.array(frame_cpu) * 1e3
    share = {part: 100.0 * c / wall for part, c in cpu.items()}
    total = sum(share.values())
    good = sum(s in ('tracking', 'acquired') for s in statuses)
    lines, ratios = icp_table(results)
    warm = ratios.get('a')
    live_sizes = [len(t['live']) for ts in trials.values() for t in ts]

    def verdict(ok):
        return 'met' if ok else '**missed**'

    out = ['# Cost with four scanners (bench/bench_cost.py)', '', 'Command: `%s`' % bench_icp.command_line(), '',
           'The industrial robot (four S300-class scanners, 541 beams, 25 Hz each, not synchronised) in '
           'industrial_hall.yaml; reference taught at the goal from all four (%d points, 3.0 m radius); combined '
           'clouds %d-%d points (median %d) after the %.0f m crop (two URG-04LX: about 1000 within 2 m, at 10 Hz). Load average (1 min, 2 cores) at the start %.2f, after '
           'the real-time run %.2f, at the end %.2f: the machine is shared with other work, timings are inflated, '
           'the ratios against the peers of the same run less so.' % (
               len(reference), min(live_sizes), max(live_sizes), int(np.median(live_sizes)),
               loop.combiner_values(industrial_sim(), COMBINER)['crop_radius'], load_start[0],
               load_real_time[0], load_end[0]), '',
           '## Real time (%.0f s, %d clouds, %d of them trusted)' % (args.seconds, len(ms), good), '',
           '| figure | value | target | |', '|---|---|---|---|',
           "| aligner, cloud in to Target out, p50 | %.2f ms | | |" % p50,
           "| aligner, cloud in to Target out, p99 | %.2f ms (max %.2f ms) | <= %.0f ms | %s |" % (
               p99, ms.max(), TARGETS['p99_ms'], verdict(p99 <= TARGETS['p99_ms'])),
           '| the same frames in CPU time (what the load does not add), p50 / p99 | %.2f / %.2f ms | | |' % (
               np.percentile(cpu_ms, 50), np.percentile(cpu_ms, 99)),
           '| CPU, scan_combiner | %.1f %% of one core | | |' % share['scan_combiner'],
           '| CPU, aligner | %.1f %% | | |' % share['aligner'],
           '| CPU, controller (Dock session at %.0f Hz) | %.1f %% | | |' % (CONTROL_RATE, share['controller']),
           '| CPU, the package | %.1f %% of one core | <= %.0f %% | %s |' % (
               total, TARGETS['cpu_percent'], verdict(total <= TARGETS['cpu_percent'])), '',
           "CPU: process time over the package's calls only (the simulator and the pacing loop left out), over the "
           "wall time; rospy's (de)serialisation and transport are not in it.", '',
           "## ICP against bench/bench_icp.py's peers, the same four-scanner clouds", '',
           '%d trials per case, each timed %d times, bench_icp.CONFIG; peers: %s.' % (
               args.trials, args.reps, '; '.join(notes)), '']
    if warm:
        out += ['Warm frame (a): ours point_to_line %.2fx the fastest peer (%s); target <= %.1fx: %s.' % (
            warm[0], warm[1], TARGETS['warm_ratio'], verdict(warm[0] <= TARGETS['warm_ratio'])), '']
    else:
        out += ['Warm frame (a): no peer ran (see above), no ratio.', '']
    out += lines
    text = '\n'.join(out) + '\n'
    with open(args.out, 'w') as f:
        f.write(text)
    print(text)


if __name__ == '__main__':
    sys.exit(main())
