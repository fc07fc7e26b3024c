# scan_combiner for the industrial robot, loaded over config/scan_combiner.yaml (the rows, their units and
# ranges are there): four SICK S300-class scanners at the corners of the 2.0 m x 1.0 m base (interface.md
# "Industrial robot"; config/simulator_industrial.yaml simulates them), 25 Hz, not synchronised.
scanners:
  - {name: laser_front_left, pose: [1.0, 0.5, 0.785398163]}
  - {name: laser_front_right, pose: [1.0, -0.5, -0.785398163]}
  - {name: laser_rear_right, pose: [-1.0, -0.5, -2.356194490]}
  - {name: laser_rear_left, pose: [-1.0, 0.5, 2.356194490]}
motion_compensation: true   # four scanners 10 ms apart on a driving base: each beam moved to the cloud's stamp
crop_radius: 4.0            # [m] the body alone reaches 1.12 m from its centre: the dock lies farther out
self_filter_radius: 1.15     # [m] the body reaches 1.12 m: closer points are its own (the scanners see its
                            # sides), which a turn's path check would take for an obstacle (Teach cuts the same)
pair_slop: 0.04             # [s] the four scans of one 40 ms cycle lie within one period of the newest
single_timeout: 0.1         # [s] a scanner silent this long (2.5 of its 40 ms periods: a loaded host delays
                            # scans by tens of ms) is overdue, its group goes without it
expected_scan_rate: 25.0    # [Hz] S300: 40 ms cycle
slow_scan_rate: 20.0        # [Hz]
