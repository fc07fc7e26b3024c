"""The experiments' table from a rosbag of a run (experiments --replay BAG).

Reads /ground_truth/pose, /controller/state and the runner's /experiments/trial
markers ('profile family index start|end result') from the bag; needs the
run's goal.yaml in --out. Writes replayed_trials.csv and replayed_report.md.
"""
import collections
import os

import yaml

from laser_node import evaluation
from laser_node.geometry import quaternion_yaw
from laser_node_ros.trial_outcome import FINAL_WINDOW, average_pose, finished_at, record_outcome

REPLAY_TOPICS = ('/ground_truth/pose', '/controller/state', '/experiments/trial')


def replay(bag_file, out_dir):
    """The same table from a recording of a run (ground truth, controller state, trial markers).

    Returns 0; RuntimeError says what is missing or unreadable.
    """
    import rosbag
    goal_file = os.path.join(out_dir, 'goal.yaml')
    if not os.path.exists(goal_file):
        raise RuntimeError('%s is missing: the replay needs the goal pose measured at calibration; give as --out '
                      'the folder of the recorded run' % goal_file)
    with open(goal_file) as f:
        goal = tuple(yaml.safe_load(f)['goal'])
    trials, current, states = [], None, []
    recent = collections.deque()  # (stamp, pose) of the last FINAL_WINDOW of ground truth
    # The simulator's time, from the ground truth's stamps: the bag's own times are wall
    # time when rosbag record started before the run set /use_sim_time.
    now = None
    try:
        bag = rosbag.Bag(bag_file)
    except (OSError, rosbag.ROSBagException) as exc:
        raise RuntimeError('cannot read %s: %s' % (bag_file, exc))
    with bag:
        for topic, msg, t in bag.read_messages(topics=list(REPLAY_TOPICS)):
            if topic == '/ground_truth/pose':
                q = msg.pose.orientation
                gt = (msg.pose.position.x, msg.pose.position.y,
                      quaternion_yaw(q))
                now = msg.header.stamp.to_sec()
                recent.append((now, gt))
                while recent[0][0] < now - FINAL_WINDOW:
                    recent.popleft()
                if current is not None and current[1] is None:
                    current[1] = gt
            elif now is None:
                continue  # before the simulator ran: no trial yet
            elif topic == '/controller/state':
                states.append((now, msg.data))
            else:
                words = msg.data.split()
                if words[3] == 'start':
                    current, states = [words[:3], None, now], []
                elif current is not None and current[1] is not None:
                    profile, family, index = current[0]
                    start = current[1]
                    final = average_pose([pose for _, pose in recent])
                    trial = evaluation.Trial(profile, family, int(index), *start)
                    record_outcome(trial, goal, final, states, current[2], finished_at(states, now),
                                   ' '.join(words[4:]))
                    trials.append(trial)
                    current = None
    if not trials:
        raise RuntimeError('%s holds no complete trial (record %s during a run)' % (bag_file, ' '.join(REPLAY_TOPICS)))
    evaluation.write_csv(os.path.join(out_dir, 'replayed_trials.csv'), trials)
    text = evaluation.markdown_report(trials, goal, [], title='laser_node docking experiments (replayed)')
    evaluation.atomic_write(os.path.join(out_dir, 'replayed_report.md'), lambda tmp: open(tmp, 'w').write(text))
    print('experiments: %d trials replayed, report %s' % (len(trials), os.path.join(out_dir, 'replayed_report.md')))
    return 0
