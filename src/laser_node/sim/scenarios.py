"""Docking scenarios in one process: the simulator core at the goal, calibrated, and put down to dock.

The in-process tests (test/), the rostest checks that need files to start
from, and the benchmarks (bench/) set their scenes up with these, through the
same laser_node.pipeline values as the nodes (laser_node.sim.loop).
"""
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
              docking=None, **controller):
    """Put the robot down at `start_in_goal` (goal frame) and dock as autostart does (loop.dock); `controller`,
    `aligner`, `docking` (the controller's docking-server rows): parameter overrides."""
    sim.set_pose(sim.time, *geometry.compose_se2(goal, start_in_goal))
    sim.advance_to(sim.time + 0.5)
    return loop.dock(sim, reference, right_to_left, {'controller': controller, 'aligner': aligner, 'docking': docking},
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
