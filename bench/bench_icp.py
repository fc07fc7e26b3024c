#!/usr/bin/env python3
"""Benchmark of laser_node.icp against Open3D and small_gicp on the docking workload.

    ./run.sh shell /usr/bin/python3 bench/bench_icp.py [--trials 50] [--reps 5]

Workload (seeded, reproducible): a right-angle dock (two 1 m boards, three
3 cm battens) in a room with walls and a box, seen by two URG-04LX scanners
mounted as in the simulator (interface.md), ray cast. Range noise is Gaussian,
sigma 10 mm up to 1 m and 1 % of the range beyond: the datasheet's +-30 mm /
+-3 % taken as 3 sigma bounds. Per trial a fresh reference (docked pose,
points within 0.8 m of the robot centre) and a fresh live cloud (robot within
0.3 m / 10 deg of the docked pose, cropped to 2 m) are drawn; the initial
guess is the true reference -> live pose perturbed by exactly the case's
offset (random direction and sign):
(a) previous frame 3 cm / 1 deg, (b) 0.2 m / 5 deg, (c) 0.5 m / 15 deg,
(d) 1 m / 30 deg.

Ours run with CONFIG below, the settings the results in bench/README.md were
measured with (the aligner node's own are in config/aligner.yaml);
`--normal-radius` overrides its normal_radius.

Every method gets the same clouds, 1 cm voxels, the same coarse-to-fine
correspondence distances and iteration cap per stage, and the closest
equivalent of the same stopping thresholds. Time is per alignment and covers
all a frame costs (voxel filter of the live cloud, search structures,
normals/covariances of the live cloud where a method needs them, all
stages), single thread, each trial timed `--reps` times. The reference side
is prepared once per trial, outside the timing, for every method: Open3D's
point-to-plane gets our point_to_line target (line-smoothed points with our
2D normals: its own normals of a flat cloud would be +-z), the other peers
our point_to_point target (voxel filtered only). Coarse stages are
point-to-point for everyone, as in ours; the warm start (a) runs only the
final stage for everyone (ours: warm_start=True). Open3D's stopping rule
has no step test like ours (transformation_epsilon): it stops when no pair
enters or leaves and the RMSE holds, on some frames later than ours; in (a)
it also runs capped at our iteration count of that trial, the same work as
ours. Peers run
in bench/.venv (bench/requirements-peers.txt) in a subprocess; if that venv
or a peer is missing, the table says so and ours still run.

Success: final error below 1 cm and 0.5 deg. Floor: the Cramer-Rao bound of
the planar pose from the noise-free geometry: covariance = inverse
point-to-line information of the live points that see the referenced part of
the world + that of the reference points, each point weighted by 1/sigma^2
with sigma the range noise projected across the surface. The table gives the
median error of an efficient estimator with that covariance (sampled), so
that it compares with the methods' median errors.

Writes the markdown table to bench/results_icp.md and prints it.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
VENV_PY = HERE / '.venv' / 'bin' / 'python'

CASES = [('a', 'previous frame', 0.03, 1.0), ('b', '0.2 m / 5 deg', 0.2, 5.0),
         ('c', '0.5 m / 15 deg', 0.5, 15.0), ('d', '1 m / 30 deg', 1.0, 30.0)]
SUCCESS_M, SUCCESS_DEG = 0.01, 0.5     # docking accuracy reached
BASIN_M, BASIN_DEG = 0.05, 5.0         # right basin (not a 45 / 90 deg alias)

# Shared by every method (ours as IcpAligner arguments; peers mapped below).
CONFIG = dict(max_iterations=30, transformation_epsilon=1e-8, euclidean_fitness_epsilon=1e-6,
              max_correspondence_distance=0.1, coarse_distances=(2.0, 1.0, 0.6), coarse_max_iterations=10,
              voxel_size=0.01,
              normal_radius=0.04)
REFERENCE_RADIUS, CROP_RADIUS = 0.8, 2.0


# ----------------------------------------------------------------- the world
def se2(x, y, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    t = np.eye(4)
    t[:2, :2] = [[c, -s], [s, c]]
    t[:2, 3] = (x, y)
    return t


def pose_error(estimate, truth):
    e = np.linalg.inv(truth) @ estimate
    return float(np.hypot(e[0, 3], e[1, 3])), float(abs(np.degrees(np.arctan2(e[1, 0], e[0, 0]))))


def world_segments():
    """Line segments (a, b) of the dock, its battens, the room and a box [m]."""
    corner = np.array([0.75, 0.0])
    segs = []
    for direction, battens in (((-1.0, 1.0), (0.25, 0.6)), ((-1.0, -1.0), (0.4,))):
        d = np.array(direction) / np.sqrt(2.0)
        segs.append((corner, corner + d))
        inward = np.array([-d[1], d[0]])
        if inward @ -corner < 0:
            inward = -inward
        for t in battens:
            a, b, h = corner + d * t, corner + d * (t + 0.04), inward * 0.03
            segs += [(a, a + h), (a + h, b + h), (b + h, b)]
    segs += [((1.6, -1.8), (1.6, 1.8)), ((-1.4, 1.5), (1.6, 1.5)), ((-1.4, -1.7), (1.6, -1.7)),
             ((-0.6, 0.9), (-0.3, 0.9)), ((-0.3, 0.9), (-0.3, 1.2))]
    return np.array([[np.asarray(a, float), np.asarray(b, float)] for a, b in segs])


SEGMENTS = world_segments()
MOUNTS = [(0.10, 0.10, 1.1781), (0.10, -0.10, -1.1781)]     # interface.md
ANGLE_MIN, ANGLE_INC, BEAMS, RANGE_MAX = -2.0862138, 0.0061359233, 681, 5.6  # URG-04LX


def ray_cast(origin, angles):
    """Range and segment index of the first hit of each beam (inf, -1: none)."""
    d = np.stack([np.cos(angles), np.sin(angles)], 1)[:, None, :]
    a, e = SEGMENTS[None, :, 0], (SEGMENTS[:, 1] - SEGMENTS[:, 0])[None]
    w = a - origin
    den = d[..., 1] * e[..., 0] - d[..., 0] * e[..., 1]
    with np.errstate(divide='ignore', invalid='ignore'):
        r = (w[..., 1] * e[..., 0] - w[..., 0] * e[..., 1]) / den
        u = (d[..., 0] * w[..., 1] - d[..., 1] * w[..., 0]) / den
    r = np.where((np.abs(den) > 1e-12) & (r > 0.02) & (u >= 0) & (u <= 1), r, np.inf)
    idx = np.argmin(r, 1)
    rr = r[np.arange(len(r)), idx]
    return rr, np.where(np.isfinite(rr), idx, -1)


def scan(pose, rng):
    """Both scanners at robot world pose (x, y, yaw), robot frame ->
    (noisy points, noise-free points, surface normals, noise sigma across the surface)."""
    tw = se2(*pose)
    out = []
    for mx, my, myaw in MOUNTS:
        ts = tw @ se2(mx, my, myaw)
        ang = ANGLE_MIN + ANGLE_INC * np.arange(BEAMS)
        r, seg = ray_cast(ts[:2, 3], np.arctan2(ts[1, 0], ts[0, 0]) + ang)
        keep = (seg >= 0) & (r < RANGE_MAX)
        r, ang, seg = r[keep], ang[keep], seg[keep]
        sigma = np.where(r <= 1.0, 0.01, 0.01 * r)
        noisy = r + rng.standard_normal(r.size) * sigma
        mount = se2(mx, my, myaw)[:2][:, [0, 1, 3]]
        to_base = lambda rr: np.column_stack([rr * np.cos(ang), rr * np.sin(ang), np.ones_like(rr)]) @ mount.T
        e = SEGMENTS[seg, 1] - SEGMENTS[seg, 0]
        n_world = np.column_stack([-e[:, 1], e[:, 0]]) / np.linalg.norm(e, axis=1)[:, None]
        n_base = n_world @ tw[:2, :2]     # rotate world normals into the robot frame
        beam = np.column_stack([np.cos(ang + myaw), np.sin(ang + myaw)])
        # Range noise seen across the surface: sigma * |cos(incidence)|.
        across = sigma * np.maximum(np.abs(np.sum(n_base * beam, 1)), 0.05)
        out.append((to_base(noisy), to_base(r), n_base, across))
    return tuple(np.concatenate(parts) for parts in zip(*out))


def information(points, normals, sigma):
    j = np.column_stack([normals[:, 0], normals[:, 1],
                         normals[:, 1] * points[:, 0] - normals[:, 0] * points[:, 1]])
    return (j / sigma[:, None] ** 2).T @ j


def make_trial(rng, offset_m, offset_deg):
    ref, ref_clean, ref_n, ref_s = scan((0.0, 0.0, 0.0), rng)
    keep = np.hypot(ref[:, 0], ref[:, 1]) < REFERENCE_RADIUS
    ref, ref_clean, ref_n, ref_s = ref[keep], ref_clean[keep], ref_n[keep], ref_s[keep]
    r, a = 0.3 * np.sqrt(rng.random()), rng.uniform(-np.pi, np.pi)
    pose = (r * np.cos(a), r * np.sin(a), np.radians(rng.uniform(-10, 10)))
    live, live_clean, live_n, live_s = scan(pose, rng)
    keep = np.hypot(live[:, 0], live[:, 1]) < CROP_RADIUS
    live, live_clean, live_n, live_s = live[keep], live_clean[keep], live_n[keep], live_s[keep]
    truth = np.linalg.inv(se2(*pose))   # reference (docked robot) -> live robot frame
    # Cramer-Rao floor: live points that see the referenced part of the world.
    world = live_clean @ se2(*pose)[:2, :2].T + np.array(pose[:2])
    overlap = np.hypot(world[:, 0], world[:, 1]) < REFERENCE_RADIUS
    cov = (np.linalg.inv(information(live_clean[overlap], live_n[overlap], live_s[overlap]))
           + np.linalg.inv(information(ref_clean, ref_n, ref_s)))
    direction = rng.uniform(-np.pi, np.pi)
    perturb = se2(offset_m * np.cos(direction), offset_m * np.sin(direction),
                  np.radians(offset_deg) * rng.choice([-1.0, 1.0]))
    # Errors an efficient estimator would make, to compare medians with medians.
    floor = rng.multivariate_normal(np.zeros(3), cov, 200)
    return dict(reference=ref, live=live, truth=truth, guess=truth @ perturb,
                floor_m=np.hypot(floor[:, 0], floor[:, 1]), floor_deg=np.degrees(np.abs(floor[:, 2])))


def make_trials(n_trials):
    trials = {}
    for k, (case, _, off_m, off_deg) in enumerate(CASES):
        rng = np.random.default_rng(1000 + k)
        trials[case] = [make_trial(rng, off_m, off_deg) for _ in range(n_trials)]
    return trials


def command_line():
    """How this run was started, for its results file."""
    script = os.path.relpath(os.path.abspath(sys.argv[0]), HERE.parent)
    return ' '.join(['./run.sh shell /usr/bin/python3', script] + sys.argv[1:])


def timed(fn, reps):
    times, out = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, times


# ---------------------------------------------------------------------- ours
def stages(case):
    """(max correspondence distance, iteration cap, coarse?) of each stage: the
    warm start (a) runs only the final stage, as ours does with warm_start."""
    final = [(CONFIG['max_correspondence_distance'], CONFIG['max_iterations'], False)]
    if case == 'a':
        return final
    cap = min(CONFIG['coarse_max_iterations'], CONFIG['max_iterations'])
    return [(d, cap, True) for d in CONFIG['coarse_distances']] + final


def run_ours(trials, reps):
    from laser_node import icp
    modes = [('ours point_to_line', dict(metric='point_to_line'), 'abcd', True),
             ('ours point_to_point', dict(metric='point_to_point'), 'abcd', True),
             ('ours point_to_line, no warm start', dict(metric='point_to_line'), 'a', False),
             ('ours point_to_line, 1 stage (no coarse)', dict(metric='point_to_line',
                                                           coarse_distances=()), 'bcd', False),
             ('ours point_to_point, 1 stage (the thesis)', dict(metric='point_to_point',
                                                             coarse_distances=()), 'bcd', False)]
    results, prepared = {}, {}
    for name, extra, cases, warm in modes:
        cfg = dict(CONFIG, **extra)
        for case in cases:
            rows = []
            for t in trials[case]:
                aligner = icp.IcpAligner(**cfg)
                aligner.set_reference(t['reference'])   # once per reference
                res, times = timed(lambda: aligner.align_reference_onto(
                    t['live'], t['guess'], warm_start=warm and case == 'a'), reps)
                err_m, err_deg = pose_error(res.transform, t['truth'])
                rows.append(dict(times=times, iterations=res.iterations, err_m=err_m, err_deg=err_deg))
                if name in ('ours point_to_line', 'ours point_to_point'):
                    prepared.setdefault((name, case), []).append(
                        (aligner.reference_points(), aligner.reference_normals(), res.iterations))
            results[(name, case)] = rows
    return results, prepared


# --------------------------------------------------------------------- peers
def run_peers(npz_path, reps):
    """Runs in bench/.venv. Everything aligns live (source) onto the reference
    (target) and the result is inverted, as ours does."""
    os.environ.setdefault('OMP_NUM_THREADS', '1')
    data = np.load(npz_path, allow_pickle=False)
    cases = [c[0] for c in CASES]
    n = int(data['n_trials'])
    vox, fit_eps = CONFIG['voxel_size'], CONFIG['euclidean_fitness_epsilon']
    trans_eps = float(np.sqrt(CONFIG['transformation_epsilon']))
    rot_eps = float(np.arccos(1.0 - CONFIG['transformation_epsilon']))
    out, notes = {}, []

    methods = {}
    try:
        import open3d as o3d
        o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
        reg = o3d.pipelines.registration
        p2p, p2plane = (reg.TransformationEstimationPointToPoint(),
                        reg.TransformationEstimationPointToPlane())

        def o3d_prepare(ref, normals):
            target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(ref))
            if normals is not None:
                target.normals = o3d.utility.Vector3dVector(normals)
            return target

        def o3d_method(fine, our_cap=False):
            def align(target, live, guess, case, our_iterations):
                src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(live)).voxel_down_sample(vox)
                t = np.linalg.inv(guess)
                for d, cap, coarse in stages(case):
                    criteria = reg.ICPConvergenceCriteria(relative_fitness=fit_eps, relative_rmse=fit_eps,
                                                          max_iteration=our_iterations if our_cap else cap)
                    t = reg.registration_icp(src, target, d, t, p2p if coarse else fine,
                                             criteria).transformation
                return np.linalg.inv(t), our_iterations if our_cap else None
            return align
        methods['Open3D point-to-plane (our 2D normals)'] = (o3d_prepare, o3d_method(p2plane), True, cases)
        # Open3D's criteria have no step test (ours: transformation_epsilon): it stops when no
        # pair enters or leaves and the RMSE holds to 1e-6 m, later than ours on some frames.
        # Capped at our iteration count it does the same work as ours (warm start: one stage).
        methods['Open3D point-to-plane, our iteration count'] = (o3d_prepare, o3d_method(p2plane, True), True,
                                                                 ['a'])
        methods['Open3D point-to-point'] = (o3d_prepare, o3d_method(p2p), False, cases)
        notes.append('Open3D %s' % o3d.__version__)
    except Exception as e:  # noqa: BLE001 - any import failure is reported
        notes.append('Open3D unavailable: %s' % e)
    try:
        import small_gicp

        def sg_prepare(ref, normals):
            target = small_gicp.PointCloud(ref)
            tree = small_gicp.KdTree(target, num_threads=1)
            small_gicp.estimate_normals_covariances(target, tree, num_neighbors=20, num_threads=1)
            return target, tree

        def sg_method(fine):
            def align(prepared, live, guess, case, our_iterations):
                target, tree = prepared
                src = small_gicp.voxelgrid_sampling(live, vox, num_threads=1)
                if fine != 'ICP':
                    src_tree = small_gicp.KdTree(src, num_threads=1)
                    small_gicp.estimate_covariances(src, src_tree, num_neighbors=20, num_threads=1)
                t, it = np.linalg.inv(guess), 0
                for d, cap, coarse in stages(case):
                    r = small_gicp.align(target, src, tree, t,
                                         registration_type='ICP' if coarse else fine,
                                         max_correspondence_distance=d, num_threads=1,
                                         max_iterations=cap, rotation_epsilon=rot_eps,
                                         translation_epsilon=trans_eps)
                    t, it = r.T_target_source, it + r.iterations
                return np.linalg.inv(t), it
            return align
        methods['small_gicp ICP'] = (sg_prepare, sg_method('ICP'), False, cases)
        methods['small_gicp GICP'] = (sg_prepare, sg_method('GICP'), False, cases)
        notes.append('small_gicp (PyPI small-gicp). Its covariances of a flat cloud regularise '
                     'to diag(1, 1, 1e-3), isotropic in the plane, so its GICP gives exactly the '
                     'poses of its ICP; its PLANE_ICP is left out: its own 3D normals of a flat '
                     'cloud are all +-z, so it does not move')
    except Exception as e:  # noqa: BLE001
        notes.append('small_gicp unavailable: %s' % e)

    for name, (prepare, align, with_normals, method_cases) in methods.items():
        for case in method_cases:
            rows = []
            for i in range(n):
                key = '%s_%d_' % (case, i)
                # Point-to-plane gets our point_to_line target (line-smoothed
                # points and 2D normals); the others our point_to_point one
                # (voxel filtered only).
                target = (prepare(data[key + 'target'], data[key + 'normals']) if with_normals
                          else prepare(data[key + 'raw'], None))
                live, guess, truth = data[key + 'live'], data[key + 'guess'], data[key + 'truth']
                ours = int(data[key + 'iterations'])
                (est, iterations), times = timed(lambda: align(target, live, guess, case, ours), reps)
                err_m, err_deg = pose_error(est, truth)
                rows.append(dict(times=times, iterations=iterations, err_m=err_m, err_deg=err_deg))
            out['%s|%s' % (name, case)] = rows
    return out, notes


def peers_in_venv(trials, prepared, reps):
    if not VENV_PY.exists():
        return {}, ['peers not run: %s missing (create it: /usr/bin/python3 -m venv '
                    '--system-site-packages bench/.venv && bench/.venv/bin/pip install -r '
                    'bench/requirements-peers.txt)' % VENV_PY]
    with tempfile.TemporaryDirectory() as tmp:
        arrays = {'n_trials': np.array(len(next(iter(trials.values()))))}
        for case, case_trials in trials.items():
            for i, t in enumerate(case_trials):
                key = '%s_%d_' % (case, i)
                target, normals, iterations = prepared[('ours point_to_line', case)][i]
                raw = prepared[('ours point_to_point', case)][i][0]
                arrays.update({key + 'target': target, key + 'normals': normals, key + 'raw': raw,
                               key + 'live': np.column_stack([t['live'], np.zeros(len(t['live']))]),
                               key + 'guess': t['guess'], key + 'truth': t['truth'],
                               key + 'iterations': np.array(iterations)})
        npz, js = os.path.join(tmp, 'clouds.npz'), os.path.join(tmp, 'peers.json')
        np.savez(npz, **arrays)
        env = dict(os.environ, OMP_NUM_THREADS='1')
        proc = subprocess.run([str(VENV_PY), __file__, '--peers', npz, js, '--reps', str(reps)],
                              env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            return {}, ['peers failed (exit %d): %s' % (proc.returncode, proc.stderr.strip()[-500:])]
        with open(js) as f:
            doc = json.load(f)
    return {tuple(k.split('|')): v for k, v in doc['results'].items()}, doc['notes']


# --------------------------------------------------------------------- table
def summarize(rows):
    times = np.concatenate([r['times'] for r in rows]) * 1e6
    err_m = np.array([r['err_m'] for r in rows])
    err_deg = np.array([r['err_deg'] for r in rows])
    its = [r['iterations'] for r in rows if r['iterations'] is not None]
    ok = (err_m < SUCCESS_M) & (err_deg < SUCCESS_DEG)
    basin = (err_m < BASIN_M) & (err_deg < BASIN_DEG)
    return dict(median_us=float(np.median(times)), p99_us=float(np.percentile(times, 99)),
                iterations=float(np.median(its)) if its else None,
                err_mm=float(np.median(err_m[basin]) * 1e3) if basin.any() else float('nan'),
                err_deg=float(np.median(err_deg[basin])) if basin.any() else float('nan'),
                success=float(ok.mean()), basin=float(basin.mean()))


def table(results, trials, notes, reps):
    names = []
    for name, _ in results:
        if name not in names:
            names.append(name)
    lines = ['| case | method | median us | p99 us | time / ours p2l | iterations | '
             'median error mm / deg | error / floor (mm, deg) | success | in basin |',
             '|---|---|---|---|---|---|---|---|---|---|']
    for case, label, off_m, off_deg in CASES:
        floor_m = float(np.median(np.concatenate([t['floor_m'] for t in trials[case]])))
        floor_deg = float(np.median(np.concatenate([t['floor_deg'] for t in trials[case]])))
        base = summarize(results[('ours point_to_line', case)])
        for name in names:
            if (name, case) not in results:
                continue
            s = summarize(results[(name, case)])
            its = '-' if s['iterations'] is None else '%.0f' % s['iterations']
            lines.append('| (%s) %s | %s | %.0f | %.0f | %.2f | %s | %.2f / %.3f | %.2f, %.2f | '
                         '%.0f %% | %.0f %% |' % (
                             case, label, name, s['median_us'], s['p99_us'],
                             s['median_us'] / base['median_us'], its, s['err_mm'], s['err_deg'],
                             s['err_mm'] / (floor_m * 1e3), s['err_deg'] / floor_deg,
                             100 * s['success'], 100 * s['basin']))
        lines.append('| (%s) | Cramer-Rao floor (median error) | | | | | %.2f / %.3f | 1, 1 | | |' % (
            case, floor_m * 1e3, floor_deg))
    # The per-case medians of 50 trials scatter by ~20 %: pool the cases too.
    pooled = []
    for name in names:
        cases = [c for c, *_ in CASES if (name, c) in results]
        if len(cases) < len(CASES):
            continue
        rows = [r for c in cases for r in results[(name, c)]]
        basin = [(r['err_m'], r['err_deg']) for r in rows
                 if r['err_m'] < BASIN_M and r['err_deg'] < BASIN_DEG]
        fm = np.median(np.concatenate([t['floor_m'] for c in cases for t in trials[c]]))
        fd = np.median(np.concatenate([t['floor_deg'] for c in cases for t in trials[c]]))
        if basin:
            e = np.median(np.array(basin), 0)
            pooled.append('| %s | %.2f / %.3f | %.2f, %.2f |' % (name, e[0] * 1e3, e[1],
                                                                 e[0] / fm, e[1] / fd))
    n = len(next(iter(trials.values())))
    sizes = [(len(t['reference']), len(t['live'])) for ts in trials.values() for t in ts]
    ref_n, live_n = np.array(sizes).T
    head = ['# ICP benchmark (bench/bench_icp.py)', '', 'Command: `%s`' % command_line(), '',
            '%d seeded trials per case, each timed %d times; reference %d-%d points (median %d), '
            'live %d-%d (median %d) before the 1 cm voxel filter; single thread; all ratios '
            'from this run. Success: final error < %.0f mm and < %.1f deg (docking accuracy); '
            'in basin: < %.0f mm and < %.0f deg (not a 45/90 deg alias); errors are medians over '
            'the in-basin trials.' % (
                n, reps, ref_n.min(), ref_n.max(), np.median(ref_n), live_n.min(), live_n.max(),
                np.median(live_n), SUCCESS_M * 1e3, SUCCESS_DEG, BASIN_M * 1e3, BASIN_DEG),
            '', 'Load average at the end: %.2f (2 cores); timings of a loaded machine are '
            'inflated, the ratios less so.' % os.getloadavg()[0],
            '', 'Config: %s. Peers: %s.' % (
                ', '.join('%s=%s' % kv for kv in CONFIG.items()), '; '.join(notes)), '']
    tail = ['', 'All four cases pooled (%d trials):' % (n * len(CASES)), '',
            '| method | median error mm / deg | error / floor (mm, deg) |', '|---|---|---|'] + pooled
    return '\n'.join(head + lines + tail) + '\n'


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--trials', type=int, default=50)
    ap.add_argument('--reps', type=int, default=5)
    ap.add_argument('--peers', nargs=2, metavar=('NPZ', 'JSON'), help=argparse.SUPPRESS)
    ap.add_argument('--normal-radius', type=float, default=CONFIG['normal_radius'])
    ap.add_argument('--out', default=str(HERE / 'results_icp.md'))
    args = ap.parse_args()
    CONFIG['normal_radius'] = args.normal_radius
    if args.peers:
        results, notes = run_peers(args.peers[0], args.reps)
        with open(args.peers[1], 'w') as f:
            json.dump({'results': results, 'notes': notes}, f)
        return
    trials = make_trials(args.trials)
    results, prepared = run_ours(trials, args.reps)
    peer_results, notes = peers_in_venv(trials, prepared, args.reps)
    results.update(peer_results)
    text = table(results, trials, notes, args.reps)
    with open(args.out, 'w') as f:
        f.write(text)
    print(text)


if __name__ == '__main__':
    sys.exit(main())
