"""A docking trial's record from what was seen of it, for the live run and the replay alike.

Imports no rospy: the harness feeds it what it received, the replay what a
bag holds.
"""
import math

from laser_node import evaluation

FINAL_WINDOW = 0.5  # [s] of ROS time the final pose is averaged over: the ground truth is noisy, as Vicon is
FINISHED = ('docked', 'failed')   # the controller's states that end a docking


def average_pose(samples):
    x = sum(s[0] for s in samples) / len(samples)
    y = sum(s[1] for s in samples) / len(samples)
    yaw = math.atan2(sum(math.sin(s[2]) for s in samples), sum(math.cos(s[2]) for s in samples))
    return x, y, yaw



def docking_began(states, launched):
    """When the docking began: the controller's first state (it is up and searching), else the launch.

    Starting three nodes costs seconds of wall time, more of ROS time at a
    speed factor above 1, and says nothing of the docking.
    """
    return states[0][0] if states else launched


def finished_at(states, otherwise):
    """When the controller first said a FINISHED state, from its (t, state) list; `otherwise` if it did not."""
    return next((t for t, state in states if state in FINISHED), otherwise)


def phase_durations(states, end):
    parts = []
    for i, (t, state) in enumerate(states):
        t_next = states[i + 1][0] if i + 1 < len(states) else end
        parts.append('%s %.1fs' % (state, t_next - t))
    return '; '.join(parts)




def record_outcome(trial, goal, final, states, launched, ended, result):
    """Fill in `trial` (an evaluation.Trial) from its final pose, the controller's (t, state) and the result.

    launched: ROS time the pipeline was started; ended: when the trial was over.
    """
    trial.final_x, trial.final_y, trial.final_yaw = final
    (trial.error_x_mm, trial.error_y_mm, trial.position_error_mm,
     trial.heading_error_deg) = evaluation.final_error(goal, final)
    trial.time_s = ended - docking_began(states, launched)
    trial.phases = phase_durations(states, ended)
    trial.result = result
