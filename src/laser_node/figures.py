"""The experiments' figures (matplotlib, no display needed): thesis figs. 5.4-6.8 analogues."""
import math

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from laser_node.evaluation import FAMILY_ORDER  # noqa: E402
from laser_node.geometry import relative_se2  # noqa: E402

COLOURS = {'near': 'tab:blue', 'far': 'tab:orange', 'left': 'tab:green', 'right': 'tab:red'}
ROBOT_RADIUS = 0.178


def _world(ax, segments, labels=None):
    for i, (x1, y1, x2, y2) in enumerate(segments):
        dock = labels is not None and labels[i] == 'dock'
        ax.plot([x1, x2], [y1, y2], color='saddlebrown' if dock else 'grey', lw=2 if dock else 1)


def _pose_arrow(ax, pose, colour, length=0.12, **kw):
    ax.arrow(pose[0], pose[1], length * math.cos(pose[2]), length * math.sin(pose[2]),
             head_width=0.03, color=colour, length_includes_head=True, **kw)


def _around(ax, goal, radius):
    ax.set_xlim(goal[0] - radius, goal[0] + radius)
    ax.set_ylim(goal[1] - radius, goal[1] + radius)
    ax.set_aspect('equal')
    ax.grid(alpha=0.3)


def start_poses(path, segments, labels, goal, plan):
    """The dock with the start poses of each family (figs. 5.4-5.7)."""
    fig, ax = plt.subplots(figsize=(7, 7))
    _world(ax, segments, labels)
    for fam, poses in plan.items():
        for i, pose in enumerate(poses):
            _pose_arrow(ax, pose, COLOURS.get(fam, 'k'), label=fam if i == 0 else None)
    ax.add_patch(plt.Circle(goal[:2], ROBOT_RADIUS, fill=False, ls='--', color='k'))
    _pose_arrow(ax, goal, 'k', label='goal')
    _around(ax, goal, 1.4)
    ax.set_xlabel('x [m] (world)')
    ax.set_ylabel('y [m]')
    ax.legend(loc='upper left')
    ax.set_title('Start poses of the experiment families')
    fig.savefig(path, dpi=110, bbox_inches='tight')
    plt.close(fig)


def final_positions(path, trials, goal):
    """Final positions around the goal in the goal frame, in millimetres (figs. 6.4-6.8)."""
    profiles = sorted({t.profile for t in trials})
    fig, axes = plt.subplots(1, len(profiles), figsize=(6 * len(profiles), 6), squeeze=False)
    for ax, prof in zip(axes[0], profiles):
        group = [t for t in trials if t.profile == prof and math.isfinite(t.error_x_mm)]
        for fam in FAMILY_ORDER:
            pts = [(t.error_y_mm, t.error_x_mm) for t in group if t.family == fam]
            if pts:
                ax.scatter(*zip(*pts), color=COLOURS[fam], label=fam, s=30)
        lim = max([5.0] + [1.1 * max(abs(t.error_x_mm), abs(t.error_y_mm)) for t in group])
        for r in (1, 3, 6):
            if r <= lim:
                ax.add_patch(plt.Circle((0, 0), r, fill=False, ls=':', color='grey'))
        ax.plot(0, 0, 'k+', ms=14)
        ax.set_xlim(lim, -lim)  # y left, as seen from above with x up
        ax.set_ylim(-lim, lim)
        ax.set_aspect('equal')
        ax.grid(alpha=0.3)
        ax.set_xlabel('lateral error y [mm] (left is left)')
        ax.set_ylabel('error along the goal heading x [mm]')
        ax.set_title('Final positions, profile %s' % prof)
        ax.legend()
    fig.savefig(path, dpi=110, bbox_inches='tight')
    plt.close(fig)


def calibration_clouds(path, left, right, reference):
    """Left and right clouds after calibration, and the reference (fig. 6.2)."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 6))
    axes[0].scatter(left[:, 0], left[:, 1], s=2, color='tab:blue', label='laser_left')
    axes[0].scatter(right[:, 0], right[:, 1], s=2, color='tab:red', label='laser_right moved onto it')
    axes[0].set_title('Calibration: both clouds in the laser_left frame')
    axes[1].scatter(reference[:, 0], reference[:, 1], s=2, color='k', label='reference.pcd')
    axes[1].plot(0, 0, 'g^', ms=10, label='robot centre')
    axes[1].set_title('Reference in base_footprint (%d points)' % len(reference))
    for ax in axes:
        ax.set_aspect('equal')
        ax.grid(alpha=0.3)
        ax.legend(loc='lower left')
        ax.set_xlabel('x [m]')
        ax.set_ylabel('y [m]')
    axes[0].set_xlim(-2, 2)
    axes[0].set_ylim(-2, 2)
    fig.savefig(path, dpi=110, bbox_inches='tight')
    plt.close(fig)


def alignment_snapshots(path, snapshots):
    """The reference aligned on the live cloud, far, mid-way and near (fig. 6.3).

    `snapshots`: list of (title, live (N,3), aligned reference (M,3)) in base_footprint.
    """
    fig, axes = plt.subplots(1, max(1, len(snapshots)), figsize=(6 * max(1, len(snapshots)), 6), squeeze=False)
    for ax, (title, live, aligned) in zip(axes[0], snapshots):
        ax.scatter(live[:, 0], live[:, 1], s=2, color='tab:grey', label='combined cloud')
        ax.scatter(aligned[:, 0], aligned[:, 1], s=2, color='tab:red', label='aligned reference')
        ax.plot(0, 0, 'g^', ms=10)
        ax.set_aspect('equal')
        ax.grid(alpha=0.3)
        ax.set_xlim(-0.5, 2.0)
        ax.set_ylim(-1.25, 1.25)
        ax.set_title(title)
        ax.legend(loc='lower left')
    fig.savefig(path, dpi=110, bbox_inches='tight')
    plt.close(fig)


def _body(ax, pose, footprint, colour, **kw):
    """The outline of a rectangular body (length along its x, width) [m] at `pose`."""
    length, width = footprint
    c, s = math.cos(pose[2]), math.sin(pose[2])
    corners = [(length / 2, width / 2), (-length / 2, width / 2), (-length / 2, -width / 2), (length / 2, -width / 2)]
    ax.add_patch(plt.Polygon([(pose[0] + c * x - s * y, pose[1] + s * x + c * y) for x, y in corners], fill=False,
                             color=colour, **kw))


def trajectory(path, segments, labels, goal, samples, final, title, footprint=None, view_radius=1.4):
    """One docking: the path on the ground truth, the dock, and a zoom on the final pose.

    footprint: (length, width) [m] of a rectangular body, drawn at the start and the end (None: the
    TurtleBot's round body at the end); view_radius [m]: the half size of the view around the goal."""
    xy = np.asarray([(s[1], s[2]) for s in samples]) if samples else np.zeros((0, 2))
    fig, (ax, zoom) = plt.subplots(1, 2, figsize=(13, 6))
    _world(ax, segments, labels)
    if len(xy):
        ax.plot(xy[:, 0], xy[:, 1], color='tab:blue', label='robot centre (ground truth)')
        _pose_arrow(ax, (xy[0, 0], xy[0, 1], samples[0][3]), 'tab:blue', length=0.12 * view_radius / 1.4)
        if footprint is not None:
            _body(ax, samples[0][1:4], footprint, 'tab:blue', ls='--', label='body at the start')
    if footprint is None:
        ax.add_patch(plt.Circle(final[:2], ROBOT_RADIUS, fill=False, color='tab:blue'))
    else:
        _body(ax, final, footprint, 'tab:blue', label='body docked')
    _pose_arrow(ax, goal, 'k', label='goal', length=0.12 * view_radius / 1.4)
    _around(ax, goal, view_radius)
    ax.set_title(title)
    ax.legend(loc='upper left')
    dx, dy, dyaw = relative_se2(goal, final)
    if len(xy):
        rel = np.array([relative_se2(goal, (s[1], s[2], s[3]))[:2] for s in samples]) * 1e3
        zoom.plot(rel[:, 1], rel[:, 0], color='tab:blue', alpha=0.6)
    zoom.plot(dy * 1e3, dx * 1e3, 'o', color='tab:blue', label='final: %.1f mm, %.2f deg'
              % (math.hypot(dx, dy) * 1e3, math.degrees(dyaw)))
    zoom.plot(0, 0, 'k+', ms=16, label='goal')
    lim = max(10.0, 1.5 * math.hypot(dx, dy) * 1e3)
    zoom.set_xlim(lim, -lim)
    zoom.set_ylim(-lim, lim)
    zoom.set_aspect('equal')
    zoom.grid(alpha=0.3)
    zoom.set_xlabel('lateral y [mm]')
    zoom.set_ylabel('along the goal heading x [mm]')
    zoom.set_title('Final pose around the goal')
    zoom.legend()
    fig.savefig(path, dpi=110, bbox_inches='tight')
    plt.close(fig)
