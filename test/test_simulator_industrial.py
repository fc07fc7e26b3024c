"""The simulator's industrial robot (holonomic base, footprint, scanner models, N scanners) and the
proof that the TurtleBot default is untouched by them (laser_node.sim, no ROS master)."""
import hashlib
from pathlib import Path

import numpy as np
import pytest

from laser_node.sim import Simulation, load_world

PACKAGE = Path(__file__).resolve().parents[1]
WORLDS = PACKAGE / 'config' / 'worlds'

# sha256 of default_run_digest's outputs as the simulator produced them before the industrial robot
# was added (the TurtleBot default must stay bit for bit the same: scans, odometry, ground truth).
TURTLEBOT_DIGEST = ('df9554ae6675dc30ae077702d2e2716a8a473554758d6018b597632944f6325a', 711)


def default_run_digest(seconds=6.0):
    """sha256 over every output of a seeded default run: drive, turn, a box, a scanner silenced."""
    sim = Simulation(load_world(str(WORLDS / 'thesis_dock.yaml')), {'seed': 7})
    schedule = [(0.1 * k, 0.15, 0.0, 0.4 if k > 25 else 0.0) for k in range(40)] + [(4.0, 0.0, 0.0, 0.0)]
    digest = hashlib.sha256()
    out = []
    for t, vx, vy, wz in schedule:
        out += sim.advance_to(t)
        sim.command(t, vx, vy, wz)
        if t == 1.0:
            sim.put_box(t, 'crate', (4.3, 1.2), (0.3, 0.3), 0.2)
        if t == 2.0:
            sim.set_scanner_enabled(t, 'laser_right', False)
        if t == 3.0:
            sim.set_scanner_enabled(t, 'laser_right', True)
    out += sim.advance_to(seconds)
    for o in out:
        digest.update(('%s %r %r|' % (o.kind, o.stamp, o.time)).encode())
        if o.kind == 'scan':
            digest.update(o.name.encode() + o.frame_id.encode() + np.asarray(o.ranges, dtype=np.float32).tobytes())
        elif o.kind == 'odom':
            digest.update(repr((o.pose, o.twist, o.world_to_odom)).encode())
        elif o.kind in ('ground_truth', 'contact'):
            digest.update(repr(o.pose).encode())
    return digest.hexdigest(), len(out)


@pytest.mark.unit
def test_the_turtlebot_default_run_is_bit_for_bit_what_it_was():
    assert default_run_digest() == TURTLEBOT_DIGEST
