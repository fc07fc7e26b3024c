"""The in-process docking scenarios (laser_node.sim.scenarios), the config files, and running
independent CPU-bound work on every core, for the tests."""
import multiprocessing
import os
from pathlib import Path

import yaml

from laser_node.sim.scenarios import (DOCKING_GATE, calibrated_sim, dock_from, package_frame,  # noqa: F401
                                      reference_of, true_right_to_left, write_calibration)

CONFIG = Path(__file__).resolve().parents[1] / 'config'


def config(name):
    with open(str(CONFIG / name)) as f:
        return yaml.safe_load(f)


def on_every_core(function, items):
    """[function(item) for item in items], computed in one process per core this process may run on.

    For independent, seeded, CPU-bound work only (each call its own simulation): the results are
    those of calling one after the other, in the order of `items`. Nothing timing-sensitive may run
    beside it, since it takes every core. `function` must be a module's top-level function (the
    workers are forked and are handed it by name).
    """
    items = list(items)
    processes = min(len(os.sched_getaffinity(0)), len(items))
    if processes <= 1:
        return [function(item) for item in items]
    with multiprocessing.get_context('fork').Pool(processes) as pool:
        return pool.map(function, items, chunksize=1)
