"""Docking scenarios in one process: the simulator core at the goal, calibrated, and put down to dock.

The in-process tests (test/), the rostest checks that need files to start
from, and the benchmarks (bench/) set their scenes up with these, through the
same laser_node.pipeline values as the nodes (laser_node.sim.loop).
"""
import math
import os

from laser_node import files, geometry, icp, pipeline
from laser_node.combiner import LEFT_TO_BASE, RIGHT_TO_BASE
from laser_node.sim import loop
from laser_node.sim.simulation import Simulation
from laser_node.sim.world import load_world


# Docking does not need a precise calibration (the reference and the live cloud share the transform):
# the docking tests calibrate briefly and accept a looser uncertainty than the default gate.
DOCKING_GATE = {'max_sigma_xy': 0.005, 'max_sigma_yaw': 0.005}


def calibrated_sim(world='thesis_dock.yaml', seed=3, cycles=6, sim_overrides=None, calibration=None,
                   for_docking=False):
    """(sim, calibrator, goal) with the robot at the world's goal after an in-process calibration.

    for_docking: with DOCKING_GATE (6 cycles of 100 pairs leave the yaw 1-sigma just above the default
    gate)."""
    w = load_world(os.path.join(pipeline.config_dir(), 'worlds', world))
    cfg = {'initial_pose': list(w.goal), 'seed': seed}
    cfg.update(sim_overrides or {})
    sim = Simulation(w, cfg)
    overrides = dict(DOCKING_GATE if for_docking else {})
    overrides.update(calibration or {})
    calibrator = loop.calibrate(sim, overrides, cycles=cycles)
    return sim, calibrator, sim.true_pose()


def reference_of(calibrator):
    """(reference points, right_to_left) of the last accepted cycle."""
    accepted = [c for c in calibrator.history if c.accepted]
    if not accepted:
        raise RuntimeError('calibration accepted no cycle: %s' % calibrator.history[-1].describe())
    return accepted[-1].reference, accepted[-1].right_to_left


def dock_from(sim, goal, start_in_goal, reference, right_to_left, profile='precise', timeout=120.0, aligner=None,
              docking=None, scan_combiner=None, **controller):
    """Put the robot down at `start_in_goal` (goal frame) and dock as autostart does (loop.dock); `controller`,
    `aligner`, `docking` (the controller's docking-server rows), `scan_combiner`: parameter overrides."""
    sim.set_pose(sim.time, *geometry.compose_se2(goal, start_in_goal))
    sim.advance_to(sim.time + 0.5)
    return loop.dock(sim, reference, right_to_left, {'controller': controller, 'aligner': aligner, 'docking': docking,
                                                     'scan_combiner': scan_combiner},
                     profile,
                     timeout=timeout)


def true_right_to_left(sim=None):
    """laser_right -> laser_left as `sim` really mounts them (its robot errors), or as the contract tells."""
    left, right = ((s.mount for s in sim.scanners) if sim is not None
                   else (LEFT_TO_BASE, RIGHT_TO_BASE))
    return geometry.invert(geometry.se2_to_matrix(*left)) @ geometry.se2_to_matrix(*right)


def package_frame(sim, body_pose, left_to_base=LEFT_TO_BASE):
    """Where the package's base_footprint is, in world, when the simulated body is at `body_pose`.

    The package places base_footprint by the told mounting of laser_left; the
    simulator mounts that scanner truly elsewhere (its robot errors).
    """
    left = geometry.compose_se2(body_pose, sim.scanner('laser_left').mount)
    return geometry.compose_se2(left, geometry.invert_se2(left_to_base))


def write_calibration(folder, seed=3):
    """Calibrate in-process at the dock world's goal; write transform.txt and reference.pcd to `folder`."""
    _, calibrator, goal = calibrated_sim(seed=seed, for_docking=True)
    reference, right_to_left = reference_of(calibrator)
    transform_file = os.path.join(folder, 'transform.txt')
    reference_file = os.path.join(folder, 'reference.pcd')
    files.write_transform(transform_file, right_to_left)
    icp.write_pcd(reference_file, reference)
    return transform_file, reference_file, goal


def industrial_sim(world='industrial_hall.yaml', seed=3, pose=None, sim_overrides=None):
    """The industrial robot (config/simulator_industrial.yaml over simulator.yaml: four S300-class scanners, the
    mecanum base, not as told: its mountings and wheels drawn from `seed`) in `world`, standing at `pose`
    (world; default the world's goal)."""
    w = load_world(os.path.join(pipeline.config_dir(), 'worlds', world))
    cfg = dict(pipeline.read_config('simulator_industrial.yaml'), seed=seed, initial_pose=list(pose or w.goal))
    del cfg['world_file']
    cfg.update(sim_overrides or {})
    return Simulation(w, cfg)


def calibrated_scanners(sim):
    """The scan_combiner's ~scanners of `sim`'s robot as a calibration that hit its mountings gives them (their
    true mountings; the joint calibration's acceptance is 2 mm / 0.05 deg of them): the overrides of a robot
    whose scanners are calibrated and whose base stays not as told (wheels, turning centre)."""
    return {'scanners': [{'name': s.name, 'frame': s.frame_id, 'pose': list(s.mount)} for s in sim.scanners]}


def taught_industrial_dock(sim, scan_combiner=None, controller=None):
    """(reference, goal): the dock taught where the robot stands with the Teach path of its four scanners
    (loop.teach at the scan_combiner's mountings: the told ones, or `scan_combiner`'s overrides), and its true
    pose."""
    reference, problem = loop.teach(sim, None, controller, loop.combiner_values(sim, scan_combiner))
    if problem is not None:
        raise RuntimeError('Teach refused the dock: %s' % problem[1])
    return reference, sim.true_pose()


# The industrial robot backs onto its station, which lies behind the goal (goal frame: x forward, away from
# it). Its start families: the thesis' four (config/experiments.yaml) as seen from the station, i.e. out in
# the hall facing it (the station in view of the front scanners; the robot turns half round on the way), and
# two more, as ranges (x m, y m, yaw rad) in the goal frame: beside the goal, turned a quarter round (the
# station seen from the side), and behind, heading as the goal (the station behind the robot, out of view
# of the front scanners).
THESIS_FAMILIES = ('near', 'far', 'left', 'right')
INDUSTRIAL_FAMILIES = {
    'beside': {'x': (0.15, 0.25), 'y': (0.9, 1.1), 'yaw': (1.45, 1.7)},      # mirrored on odd draws
    'behind': {'x': (0.95, 1.05), 'y': (-0.3, 0.3), 'yaw': (-0.2, 0.2)},
}
ALL_SIDES = THESIS_FAMILIES + tuple(INDUSTRIAL_FAMILIES)


def industrial_start(family, rng, mirrored=False):
    """A start of `family` (ALL_SIDES) in the goal frame of a robot that backs onto its dock, drawn with `rng`
    (numpy Generator); `mirrored`: beside on the right instead of the left."""
    if family in THESIS_FAMILIES:
        ranges = pipeline.read_config('experiments.yaml')['families'][family]
        x, y, yaw = (rng.uniform(*ranges[k]) for k in ('x', 'y', 'yaw'))
        return geometry.compose_se2((0.0, 0.0, math.pi), (x, y, yaw))   # the thesis' start in the station's frame
    x, y, yaw = (rng.uniform(*INDUSTRIAL_FAMILIES[family][k]) for k in ('x', 'y', 'yaw'))
    return (x, -y, -yaw) if mirrored else (x, y, yaw)
