"""The whole docking pipeline in one process, on the simulator's clock, without ROS.

The same core objects the nodes use (ScanCombiner, DockAligner,
DockingController, Calibrator) are wired as the nodes wire them, with the
same latencies: a scan becomes available when its sweep ends, its cloud
carries the sweep's start stamp, the controller runs at its rate and the base
obeys after its actuation latency. It is for fast, deterministic tests and for
tuning; the ROS closed loop (rostest) remains the judge of the nodes.
"""
import math
from dataclasses import dataclass, field, fields
from typing import List

from laser_node import icp
from laser_node.aligner import AlignerParams, DockAligner
from laser_node.calibration import CalibrationParams, Calibrator
from laser_node.combiner import ScanCombiner
from laser_node.controller import DOCKED, FAILED, ControllerParams, DockingController, Target
from laser_node.scan import laser_scan_to_points
from laser_node.sim.messages import laser_scan
from laser_node.sim.simulation import GroundTruthOutput, OdomOutput, ScanOutput


def _stamp(t):
    import genpy
    return genpy.Time.from_sec(max(t, 0.0) + 1.0)


def dataclass_from(cls, values):
    """`cls` built from the keys of `values` it knows (a YAML file may hold more)."""
    names = {f.name for f in fields(cls)}
    return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in (values or {}).items() if k in names})


def scans_of(outputs):
    """LaserScan messages of the scan outputs, split by scanner: (left, right)."""
    left, right = [], []
    for o in outputs:
        if isinstance(o, ScanOutput):
            (left if o.scanner.name == 'laser_left' else right).append(
                laser_scan(o.scanner, _stamp(o.stamp), o.ranges))
    return left, right


def calibrate(sim, coarse, fine, params=None, cycles=6, scans_per_cycle=10):
    """Calibration at the robot's current pose; returns the Calibrator with its history."""
    calibrator = Calibrator(params or CalibrationParams(), coarse, fine)
    for _ in range(cycles):
        left, right = scans_of(sim.advance_to(sim.time + scans_per_cycle * 0.1 + 0.05))
        calibrator.add_scans(left, right)
        calibrator.cycle()
    return calibrator


@dataclass
class Run:
    result: str                 # docked, failed or timeout
    time: float                 # [s] from the start to the end state
    final: tuple                # ground-truth pose at the end (world)
    states: List[tuple] = field(default_factory=list)      # (t, state)
    trajectory: List[tuple] = field(default_factory=list)  # (t, x, y, yaw) ground truth
    frame_costs: List[float] = field(default_factory=list)  # [s] CPU per aligned frame
    seen: List[float] = field(default_factory=list)  # share of the reference seen, per good frame
    statuses: List[str] = field(default_factory=list)  # the aligner's status, per frame
    moved_before_fit: bool = False


def dock(sim, reference, right_to_left, controller_params, aligner_icp, aligner_params=None, refine_icp=None,
         left_to_base=(0.10, 0.10, 1.1781), crop_radius=2.0, pair_slop=0.06, rate=50.0,
         timeout=120.0, settle=1.0):
    """Dock from where the robot stands; returns a Run."""
    import time as wall
    combiner = ScanCombiner(right_to_left, left_to_base, crop_radius=crop_radius)
    aligner = DockAligner(reference, icp.IcpAligner(**aligner_icp), aligner_params or AlignerParams(),
                          icp.IcpAligner(**refine_icp) if refine_icp else None)
    controller = DockingController(controller_params)
    start = sim.time
    run = Run('timeout', math.nan, sim.true_pose())
    pending = {}
    state = None
    dt = 1.0 / rate
    t = start
    end_at = None
    while t - start < timeout:
        t += dt
        for o in sim.advance_to(t):
            if isinstance(o, OdomOutput):
                controller.add_odom(o.stamp, o.pose)
            elif isinstance(o, GroundTruthOutput):
                run.trajectory.append((o.stamp,) + tuple(o.pose))
            elif isinstance(o, ScanOutput):
                name = o.scanner.name
                pending[name] = o
                other = pending.get('laser_right' if name == 'laser_left' else 'laser_left')
                if other is None or abs(other.stamp - o.stamp) > pair_slop:
                    continue
                left = pending.pop('laser_left')
                right = pending.pop('laser_right')
                msgs = [laser_scan(s.scanner, _stamp(s.stamp), s.ranges) for s in (left, right)]
                points = combiner.combine(laser_scan_to_points(msgs[0]), laser_scan_to_points(msgs[1]))
                c0 = wall.process_time()
                stamp = max(left.stamp, right.stamp)
                a = aligner.update(points, stamp)
                run.frame_costs.append(wall.process_time() - c0)
                run.statuses.append(a.status)
                if a.good:
                    run.seen.append(a.inlier_fraction)
                x, y, angle = a.pose
                controller.add_target(Target(x, y, angle, a.fitness_score if a.good else math.inf, stamp))
        v, w = controller.step(t)
        if (v or w) and controller.state == 'searching':
            run.moved_before_fit = True
        sim.command(t, v, 0.0, w)
        if controller.state != state or (run.states and controller.detail != run.states[-1][2]):
            state = controller.state
            run.states.append((t - start, state, controller.detail))
        if state in (DOCKED, FAILED) and end_at is None:
            end_at = t
            run.result, run.time = state, t - start
        if end_at is not None and t - end_at >= settle:
            break
    for o in sim.advance_to(t + 0.1):
        if isinstance(o, GroundTruthOutput):
            run.trajectory.append((o.stamp,) + tuple(o.pose))
    run.final = sim.true_pose()
    return run
