# aligner under the thesis profile: pipeline.launch profile:=thesis loads this over aligner.yaml
# (laser_node.pipeline.node_values(..., profile='thesis') does the same in-process).
lost_fitness: 0.01        # [m^2] (> 0.0) the thesis' one gate (10 cm RMS) holds the track too
fitness_warn: 0.01        # [m^2] (> 0.0) the thesis' gate, as its controller's fitness_threshold
