"""The simulator's core: world, scanners and base, without ROS.

Modules:
  config      the parameter table: every tunable with its default, unit, range and doc; scanner models
  world       world YAML -> line segments (boxes become 4 segments)
  raycast     all beams x all segments in one numpy pass; the robot body disc
  body        the body: a disc or a rectangular footprint; clearance, contact, self-occlusion
  scanner     a scanner model under its driver (URG-04LX, S300, UST-10LX): sweep timing, noise, codes
  base        Kobuki or mecanum base: limits per axis, dead band, latency, slip, odometry
  simulation  all of it on one simulated clock; what the drivers publish, when
  clock       simulated time paced against the wall clock (speed factor)
  messages    genpy messages of the outputs, shaped as the real drivers shape them
  loop        the docking pipeline's core objects wired to a Simulation in one process
  scenarios   the scenes the tests and benchmarks start from: calibrated at the goal, put down to dock
  navigation  the navigation stand-in's planner on the world's walls and its path follower

The ROS nodes are laser_node_ros.simulator and laser_node_ros.nav_standin.
"""
from laser_node.sim.config import DEFAULTS, SIMULATOR, make_config  # noqa: F401
from laser_node.sim.simulation import Simulation  # noqa: F401
from laser_node.sim.world import World, load_world, resolve_world_file  # noqa: F401
