# controller for the industrial robot (four corner scanners, config/scan_combiner_industrial.yaml; a 2.0 m x
# 1.0 m mecanum base), loaded over the profile's YAML (config/controller_holonomic.yaml; the docking rows and
# their ranges are config/controller.yaml's). Units: metres, seconds. Only the rows the robot changes.
# Its approach: a mecanum AGV drives 0.5-1 m/s near a station (config/simulator_industrial.yaml: 1.2 m/s top);
# the profiles bound the approach at 0.3 m/s, the speed from which the robot stops within 0.5 s of a dead scanner.
far_drive_speed: 0.3      # [m/s] (> 0.0 and <= 0.3) fastest approach
# Its base (config/simulator_industrial.yaml) accelerates 0.5 m/s^2 forward, 0.4 sideways, 0.8 rad/s^2: the
# holonomic profile's approach brakes on 0.25 m/s^2 and 0.75 rad/s^2 (half its linear_acceleration and
# angular_acceleration, laser_node.controller.BRAKING_SHARE), within them.
min_angular_speed: 0.01   # [rad/s] (>= 0.0 and < ~max_angular_speed) the smallest turn command: a turn's stop comes the
                          # actuation latency (0.06 s) late, so a correction turns at least this x 0.06 s (0.03 deg; 0.03
                          # rad/s would leave 0.1 deg, turned back and forth round the goal heading); above the wheels'
                          # dead band (3 mm/s at the lever (wheel_base + track) / 2 = 1.15 m: 0.003 rad/s)
measure_frames: 10        # (>= 1) alignments averaged per still measurement: 0.4 s of the 25 Hz S300s
dock_side: rear            # (one of 'front', 'rear') it backs onto the station: staging, retries and Undock lie
                          # ahead of the goal, on the free side, not behind it inside the station
# The docking service's path check (laser_node.docking.path_obstruction):
path_half_width: 0.55     # [m] (> 0.0) half the 1.0 m width and a 5 cm margin: the band swept by a move
turning_radius: 1.12      # [m] (>= 0.0) a turn in place sweeps the disc of the body's farthest corner
                          # (hypot(1.0, 0.5) m); a move's band starts this far out along its direction
# Teach: the reference is the surroundings the four scanners see all round (the station behind, the hall).
teach:
  reference_radius: 3.0   # [m] (> 0.0) the station 1.25 m behind the centre and the bollards beside it, inside
  self_filter_radius: 1.15  # [m] (>= 0.0 and < ~teach/reference_radius) the body reaches 1.12 m
