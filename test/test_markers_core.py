"""The geometry of the rviz markers (laser_node.markers): staging pose, dock outline, state text. No ROS."""
import math

import numpy as np
import pytest

from laser_node import markers
from laser_node.geometry import compose_se2, relative_se2


def board(start, end, step=0.003):
    """Points every `step` [m] from `start` to `end`, as a scan of one flat board gives them."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    n = int(np.hypot(*(end - start)) / step) + 1
    return start + np.linspace(0.0, 1.0, n)[:, None] * (end - start)


# A right-angle dock seen from its goal (base_footprint there): the inner corner 0.47 m ahead, the boards
# at +-45 degrees, and a piece of wall 0.3 m beyond the left board's end (a gap that is no dock).
CORNER = np.array([0.47, 0.0])
LEFT_END = CORNER + 0.4 * np.array([-math.sqrt(0.5), math.sqrt(0.5)])
RIGHT_END = CORNER + 0.4 * np.array([-math.sqrt(0.5), -math.sqrt(0.5)])
WALL = board(LEFT_END + (0.0, 0.3), LEFT_END + (0.0, 0.5))
REFERENCE = np.vstack([board(LEFT_END, CORNER), board(CORNER, RIGHT_END), WALL])


def distance_to_segment(p, a, b):
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.hypot(*(p - (a + t * ab))))


def test_the_staging_pose_lies_behind_the_goal_on_its_axis_facing_the_dock():
    goal = (4.73, 2.1, 0.4)
    staging = markers.staging_pose(goal, 0.5)
    dx, dy, dyaw = relative_se2(goal, staging)
    assert (dx, dy, dyaw) == pytest.approx((-0.5, 0.0, 0.0), abs=1e-12)


def test_the_outline_runs_along_the_boards_where_the_goal_lays_them():
    goal = (4.73, 2.1, 0.4)
    segments = markers.dock_outline(REFERENCE, goal)
    assert segments.shape[1:] == (2, 2) and len(segments) > 50
    boards = [(compose_se2(goal, (*LEFT_END, 0.0)), compose_se2(goal, (*CORNER, 0.0))),
              (compose_se2(goal, (*CORNER, 0.0)), compose_se2(goal, (*RIGHT_END, 0.0))),
              (compose_se2(goal, (*WALL[0], 0.0)), compose_se2(goal, (*WALL[-1], 0.0)))]
    boards = [(np.array(a[:2]), np.array(b[:2])) for a, b in boards]
    for end in segments.reshape(-1, 2):
        assert min(distance_to_segment(end, a, b) for a, b in boards) < 1e-9
    # Thinned: no segment much shorter than the spacing; and the corner and both ends are reached.
    lengths = np.hypot(*(segments[:, 1] - segments[:, 0]).T)
    assert lengths.min() >= markers.OUTLINE_SPACING - 1e-9
    ends = segments.reshape(-1, 2)
    for point in (CORNER, RIGHT_END):
        seen = np.array(compose_se2(goal, (*point, 0.0))[:2])
        assert np.hypot(*(ends - seen).T).min() < 2 * markers.OUTLINE_SPACING


def test_the_outline_leaves_a_gap_between_separate_surfaces_open():
    segments = markers.dock_outline(REFERENCE)
    lengths = np.hypot(*(segments[:, 1] - segments[:, 0]).T)
    assert lengths.max() <= markers.OUTLINE_MAX_GAP
    # No segment joins the board's end to the wall 0.3 m beyond it.
    for a, b in segments:
        assert not (np.hypot(*(a - LEFT_END)) < 0.02 and b[1] > LEFT_END[1] + 0.1)
        assert not (np.hypot(*(b - LEFT_END)) < 0.02 and a[1] > LEFT_END[1] + 0.1)


def test_an_outline_of_too_few_or_unusable_points_is_empty_or_refused():
    assert markers.dock_outline([[1.0, 0.0]]).shape == (0, 2, 2)
    assert markers.dock_outline([[1.0, 0.0], [math.nan, 0.0]]).shape == (0, 2, 2)
    with pytest.raises(ValueError, match='shape'):
        markers.dock_outline([1.0, 2.0, 3.0])


def test_three_dimensional_reference_points_give_the_same_outline():
    flat = markers.dock_outline(REFERENCE)
    raised = markers.dock_outline(np.hstack([REFERENCE, np.full((len(REFERENCE), 1), 0.1)]))
    np.testing.assert_allclose(raised, flat)


def test_the_state_text_says_the_distance_when_robot_and_goal_are_known():
    assert markers.state_text('idle') == 'idle'
    assert markers.state_text('driving', (1.0, 2.0, 0.3), None) == 'driving'
    assert markers.state_text('driving', (1.0, 2.0, 0.3), (1.3, 2.4, 0.0)) == 'driving\n0.500 m to the goal'


def test_the_marker_colours_differ_from_each_other():
    colours = {markers.GOAL_COLOUR, markers.STAGING_COLOUR, markers.OUTLINE_COLOUR, markers.TEXT_COLOUR}
    assert len(colours) == 4
