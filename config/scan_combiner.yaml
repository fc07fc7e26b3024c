# scan_combiner (rosrun laser_node scan_combiner). Units: metres, radians, seconds.
# (In parentheses: the range; a value outside it refuses the node at start, naming it.)
left_to_base: [0.10, 0.10, 1.1781]   # [m, m, rad] mounting of laser_left in base_footprint (as at calibration)
use_tf: false             # true: left_to_base is read once at start from TF (base_footprint -> laser_left), where the
                          # robot's URDF (robot_state_publisher) publishes the scanners' mountings
tf_timeout: 5.0           # [s] (> 0.0) use_tf: how long to wait for that transform before refusing to start
crop_radius: 2.0          # [m] (> 0.0) points farther from the robot centre are room, not dock: dropped
self_filter_radius: 0.2   # [m] (>= 0.0 and < ~crop_radius) points closer are the robot's own body
pair_slop: 0.06           # [s] (> 0.0) the most two paired scans may differ in time (scanners run unsynchronised at 10 Hz)
single_timeout: 0.15      # [s] (> 0.0) a scan waiting this long for its partner is published alone
