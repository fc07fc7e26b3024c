"""The experiments' report from their trial records: report.md, the figures, the trajectories.

Imports no rospy: it reads and writes the files of a run folder (--out).
"""
import math
import os

from laser_node import evaluation
from laser_node.geometry import relative_se2


def save_trajectory(out_dir, trial, samples):
    folder = os.path.join(out_dir, 'trajectories')
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, '%s_%s_%02d.csv' % (trial.profile, trial.family, trial.index))
    import numpy as np
    evaluation.atomic_write(path, lambda tmp: np.savetxt(tmp, np.asarray(samples or np.zeros((0, 4))),
                                                          delimiter=',', header='t,x,y,yaw', fmt='%.6f'))


def load_trajectory(out_dir, trial):
    import numpy as np
    path = os.path.join(out_dir, 'trajectories', '%s_%s_%02d.csv' % (trial.profile, trial.family, trial.index))
    if not os.path.exists(path):
        return []
    data = np.loadtxt(path, delimiter=',', ndmin=2)
    return [tuple(row) for row in data]


def write_report(out_dir, world, goal, trials, plan, demo=False, robot=None):
    import numpy as np
    from laser_node import figures
    figs = []
    if demo:
        t = trials[-1]
        figures.trajectory(os.path.join(out_dir, 'demo_trajectory.png'), world.segments, world.labels, goal,
                           load_trajectory(out_dir, t), (t.final_x, t.final_y, t.final_yaw),
                           'Docking from %.2f m: %s, %.1f mm, %.2f deg, %.1f s' % (
                               math.hypot(*relative_se2(goal, (t.start_x, t.start_y, t.start_yaw))[:2]),
                               t.result, t.position_error_mm, t.heading_error_deg, t.time_s))
        figs.append(('Demo docking: trajectory and final pose', 'demo_trajectory.png'))
    else:
        figures.start_poses(os.path.join(out_dir, 'start_poses.png'), world.segments, world.labels, goal, plan)
        figs.append(('Start poses of each family (figs. 5.4-5.7)', 'start_poses.png'))
        figures.final_positions(os.path.join(out_dir, 'final_positions.png'), trials, goal)
        figs.append(('Final positions around the goal, mm (figs. 6.4-6.8)', 'final_positions.png'))
    clouds = os.path.join(out_dir, 'calibration_clouds.npz')
    if os.path.exists(clouds) and not demo:
        c = np.load(clouds)
        figures.calibration_clouds(os.path.join(out_dir, 'calibration_clouds.png'), c['left'], c['right'],
                                   c['reference'])
        figs.append(('Calibration clouds: left, right and the reference (fig. 6.2)', 'calibration_clouds.png'))
    for name in sorted(os.listdir(out_dir)):
        if name.startswith('alignment_') and name.endswith('.npz') and not demo:
            snaps = np.load(os.path.join(out_dir, name), allow_pickle=False)
            titles = [str(x) for x in snaps['titles']]
            shots = [(titles[i], snaps['live_%d' % i], snaps['aligned_%d' % i]) for i in range(len(titles))]
            png = name.replace('.npz', '.png')
            figures.alignment_snapshots(os.path.join(out_dir, png), shots)
            figs.append(('Reference aligned on the live cloud, far / mid-way / near, profile %s (fig. 6.3)'
                         % name[len('alignment_'):-4], png))
    text = evaluation.markdown_report(trials, goal, figs, robot=robot)
    evaluation.atomic_write(os.path.join(out_dir, 'report.md'), lambda tmp: open(tmp, 'w').write(text))
    summary = evaluation.summary(trials)
    for (profile, family), row in sorted(summary.items()):
        if family == 'all' or demo:
            print('experiments: %s %s: %d/%d docked, mean %.2f mm, max %.2f mm, max heading %.3f deg, '
                  'median time %.1f s' % (profile, family, row['docked'], row['n'], row['mean_mm'],
                                          row['max_mm'], row['max_heading_deg'], row['median_time_s']))
    print('experiments: report %s' % os.path.join(out_dir, 'report.md'))
