# scan_combiner (rosrun laser_node scan_combiner). Units: metres, radians, seconds.
# (In parentheses: the range; a value outside it refuses the node at start, naming it.)
scanners: []              # (a list of {name, topic?, frame?, pose?}) [] is the TurtleBot's two, laser_left/scan
                          # and laser_right/scan, merged with transform_file and left_to_base; two or more of
                          # {name, topic (default <name>/scan), frame (default the name), pose [m, m, rad] in
                          # base_footprint} merge N scanners by their mountings (scan_combiner_industrial.yaml: four)
mountings_file: ~/.ros/laser_node/mountings.yaml  # with scanners: the joint calibration's mountings, when the file
                          # exists, for every scanner it names (the list's mounting is then only a guess)
motion_compensation: false  # true: every beam (its scan's stamp + index * time_increment) is moved with odom to
                          # the robot's pose at the cloud's stamp (the newest scan's); no odom yet: merged as is,
                          # warned. Off for the TurtleBot: its docking figures are measured without it
left_to_base: [0.10, 0.10, 1.1781]   # [m, m, rad] mounting of laser_left in base_footprint (as at calibration)
use_tf: false             # true: left_to_base is read once at start from TF (base_footprint -> laser_left), where the
                          # robot's URDF (robot_state_publisher) publishes the scanners' mountings
tf_timeout: 5.0           # [s] (> 0.0) use_tf: how long to wait for that transform before refusing to start
crop_radius: 2.0          # [m] (> 0.0) points farther from the robot centre are room, not dock: dropped
self_filter_radius: 0.2   # [m] (>= 0.0 and < ~crop_radius) points closer are the robot's own body
pair_slop: 0.06           # [s] (> 0.0) the most two paired scans may differ in time (scanners run unsynchronised at 10 Hz)
single_timeout: 0.15      # [s] (> 0.0) a scan waiting this long for its partner, or whose other scanner has been
                          # silent this long (> its 0.1 s period), is published alone: a dead scanner is known
                          # 50 ms after its next scan was due
# Health on /diagnostics (laser_node.health): one status per scanner and one for the pairing.
diagnostic_period: 1.0    # [s] (> 0.0) how often /diagnostics is published (diagnostic_updater reads it too)
rate_window: 2.0          # [s] (> 0.0) the scanners' rates are measured over this much of the recent past
expected_scan_rate: 10.0  # [Hz] (> 0.0) each scanner's rate (URG-04LX: 10 Hz)
slow_scan_rate: 8.0       # [Hz] (> 0.0 and < ~expected_scan_rate) a scanner slower than this is WARN
scan_timeout: 1.0         # [s] (> 0.0) a scanner silent this long is ERROR (the aligner trusts no cloud without it)
max_scan_delay: 0.3       # [s] (> 0.0) a scan arriving this much after its stamp is WARN (a clock or the driver
                          # lagging; the URG-04LX stamps the sweep's start, 0.1 s before it is whole)
pair_offset_share: 0.8    # (> 0.0 and <= 1.0) a pair whose stamps differ by more than this share of pair_slop is
                          # WARN: the combined cloud is skewed by the motion in between
