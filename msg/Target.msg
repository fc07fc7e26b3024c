# Where the goal (the robot pose at calibration) is, seen from the robot now.
Header header          # stamp of the combined cloud it was computed from, frame base_footprint
float64 x              # goal position in the robot frame [m]
float64 y              # [m]
float64 angle          # yaw the robot must turn to at the goal to see the dock as at calibration [rad]
float64 fitness_score  # PCL ICP fitness score of the alignment (lower is better) [m^2]: mean squared distance, 0.0001 = 1 cm RMS
