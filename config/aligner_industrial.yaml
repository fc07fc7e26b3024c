# aligner for the industrial robot (four scanners, config/scan_combiner_industrial.yaml), loaded over
# aligner.yaml (laser_node.pipeline.node_values(..., profile='industrial') does the same in-process).
min_scanners: 4           # (>= 1) every scanner of the list: the reference is the surroundings all four saw
                          # at Teach, and a silent safety scanner is a fault whichever side the dock is on
