"""The ROS side of laser_node: the nodes, and what they and the experiments share.

These modules hold parameters, publishers, subscribers and timers and call
the rospy-free core in laser_node; scripts/ are two-line shims calling a
node module's main().

Nodes (each with a main()):
  scan_combiner        both scans merged into one cloud in base_footprint
  aligner              ICP of the reference onto each combined cloud; publishes the Target
  controller           drives the robot onto the goal; the docking server (Dock, Undock, Teach)
    regulation         its first part: the session it steps, cmd_vel, ~state, the obstacle check
    docking_server     its second part: the Dock, Undock and Teach actions, the dock database services
  calibration          the unattended calibration of the scanners (two, or N with ~scanners) and the reference
  simulator            the simulated robot in place of the scanner and base drivers
  nav_standin          the simulator's stand-in for the navigation stack (a move_base action server)
  experiments          the thesis' docking experiments in the simulator
Shared:
  common               reading a node's parameter table, throttled logs, a clean start, TF
  health               diagnostic_updater on /diagnostics and dynamic_reconfigure of the nodes
  markers              the controller's rviz markers
  harness              the processes and ROS side of the experiments and the rostest check nodes
  trial_outcome        a docking trial's record from what was seen of it
  experiments_replay   the experiments' table from a rosbag of a run
  experiments_report   the experiments' report: report.md, the figures, the trajectories
"""
