# laser_node simulator: the industrial robot, loaded over config/simulator.yaml (rosparam: load
# simulator.yaml, then this file; in-process: the overrides of Simulation). The rows, their units and
# ranges: config/simulator.yaml, laser_node.sim.config.SIMULATOR.
# A 2.0 m x 1.0 m mecanum base with four SICK S300-class scanners at its corners (interface.md
# "Industrial robot": names laser_front_left, laser_front_right, laser_rear_right, laser_rear_left,
# topics /<name>/scan, frames <name>), in a hall with a notched charging station it backs onto.
world_file: industrial_hall.yaml
footprint: [2.0, 1.0]              # [m] length along x, width
base_type: omni                    # mecanum: linear.x, linear.y, angular.z
wheel_separation: 0.8              # [m] left to right wheel centres
wheel_base: 1.5                    # [m] front to rear axle
max_linear_velocity: 1.2           # [m/s] forward
max_lateral_velocity: 0.8          # [m/s] sideways: mecanum rollers carry less sideways
max_angular_velocity: 1.0          # [rad/s]
max_linear_acceleration: 0.5       # [m/s^2] a heavy base
max_lateral_acceleration: 0.4      # [m/s^2]
max_angular_acceleration: 0.8      # [rad/s^2]
command_timeout: 0.5               # [s] the drive stops when commands stop this long
actuation_latency: 0.06            # [s] command to wheels (a CAN drive chain)
wheel_dead_band: 0.003             # [m/s] per wheel
wheel_slip_sigma: 0.02             # mecanum rollers slip more than rubber tyres
# The robot as built: each scanner's true mounting differs from its pose here by up to
# mounting_error_max (config/simulator.yaml), the base turns about a point up to turning_centre_max from
# base_footprint and each of the four wheels has its scale error, all drawn from ~seed.
turning_centre_max: 0.01           # [m] a long base's wheels are not where the drawing puts them
scanners:                          # phases drawn: four free-running scanners, not synchronised
  - {name: laser_front_left, model: sick_s300.yaml, pose: [1.0, 0.5, 0.785398163]}
  - {name: laser_front_right, model: sick_s300.yaml, pose: [1.0, -0.5, -0.785398163]}
  - {name: laser_rear_right, model: sick_s300.yaml, pose: [-1.0, -0.5, -2.356194490]}
  - {name: laser_rear_left, model: sick_s300.yaml, pose: [-1.0, 0.5, 2.356194490]}
