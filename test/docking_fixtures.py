"""The in-process docking scenarios (laser_node.sim.scenarios) and the config files, for the tests."""
from pathlib import Path

import yaml

from laser_node.sim.scenarios import (DOCKING_GATE, calibrated_sim, dock_from, package_frame,  # noqa: F401
                                      reference_of, true_right_to_left, write_calibration)

CONFIG = Path(__file__).resolve().parents[1] / 'config'


def config(name):
    with open(str(CONFIG / name)) as f:
        return yaml.safe_load(f)
