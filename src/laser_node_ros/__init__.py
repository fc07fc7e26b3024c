"""The ROS side of laser_node: one module per node, each with a main().

These modules hold parameters, publishers, subscribers and timers and call
the rospy-free core in laser_node. The controller node is in two parts of
its own: regulation (the session it steps, cmd_vel, ~state, the obstacle
check) and docking_server (the actions and the dock database services).
"""
