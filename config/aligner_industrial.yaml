# aligner for the industrial robot (four scanners, config/scan_combiner_industrial.yaml), loaded over
# aligner.yaml (laser_node.pipeline.node_values(..., profile='industrial') does the same in-process).
min_scanners: 2           # (>= 1) scanners a cloud must hold to be trusted. Not all four: at a station behind the
                          # robot the front scanners see nothing within the combiner's crop_radius, and their
                          # silence is the combiner's diagnostics' to report (a scanner gone quiet is named there);
                          # two scanners' points are what a trusted cloud needs. 4 asks for every scanner.
# Acquisition grid for docking from any side: with 360 deg coverage the goal may lie beside or behind the
# robot and the robot may face any way. 5 x 5 x 6 = 150 alignments (0.1-0.4 s of CPU, in the search thread
# beside the tracking); the coarse stages pull in ~0.5 m / 30 deg from each.
hypothesis_x: [-1.2, -0.6, 0.0, 0.6, 1.2]
hypothesis_y: [-1.2, -0.6, 0.0, 0.6, 1.2]
hypothesis_yaw: [-2.094, -1.047, 0.0, 1.047, 2.094, 3.14159]  # (numbers, each >= -pi and <= pi) 60 deg apart
refine_best: 30           # (>= 1) of 150: a partial fit of a few points fits closely too, so more are refined
                          # and the one seeing most of the reference wins
