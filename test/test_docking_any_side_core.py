"""The industrial robot docks from any side, in process (issue 18's acceptance, laser_node.sim.loop).

Four S300-class scanners and a mecanum base not as told (config/simulator_industrial.yaml's drawn wheel and
turning-centre errors), its scanners at a calibration's mountings (laser_node.sim.scenarios.calibrated_scanners),
a dock taught with the four-scanner Teach path at industrial_hall's station, then the holonomic profile
(config/controller_holonomic.yaml, config/controller_industrial.yaml over it) from one start of each of the
six families: the thesis' four as seen from the station, beside it and behind (the station out of view of
the front scanners)."""
import math

import numpy as np
import pytest

from laser_node import geometry
from laser_node.sim.scenarios import (ALL_SIDES, calibrated_scanners, dock_from, industrial_sim, industrial_start,
                                      taught_industrial_dock)

pytestmark = [pytest.mark.unit, pytest.mark.slow]



@pytest.fixture(scope='module')
def dockings():
    sim = industrial_sim(seed=3)
    scanners = calibrated_scanners(sim)
    reference, goal = taught_industrial_dock(sim, scanners)
    rng = np.random.default_rng(18)
    out = {}
    for i, family in enumerate(ALL_SIDES):
        start = industrial_start(family, rng, mirrored=bool(i % 2))
        run = dock_from(sim, goal, start, reference, None, profile='holonomic', aligner=None,
                        scan_combiner=scanners)
        dx, dy, dyaw = geometry.relative_se2(goal, run.final)
        out[family] = (run, math.hypot(dx, dy), abs(dyaw))
    return out


def test_every_start_docks_within_two_millimetres_and_a_tenth_of_a_degree(dockings):
    for family, (run, error, heading) in dockings.items():
        assert run.result == 'docked', (family, run.states[-1])
        assert error <= 0.002 and heading <= math.radians(0.1), (family, error, math.degrees(heading))
    assert np.mean([error for _, error, _ in dockings.values()]) <= 0.001


def test_no_start_moves_the_robot_before_the_dock_fits(dockings):
    for family, (run, _, _) in dockings.items():
        assert not run.moved_before_fit, family
        assert run.states[0][1] == 'searching', family
