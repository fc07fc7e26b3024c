"""The ROS side of laser_node: one module per node, each with a main().

These modules hold parameters, publishers, subscribers and timers and call
the rospy-free core in laser_node.
"""
