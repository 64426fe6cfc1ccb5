"""Hypervolume matches hand-computed values for 2 and 3 objectives."""

import numpy as np
import pytest

from sb3_prmorl.metrics import hypervolume


def test_two_objectives_staircase():
    # Three boxes stacked as a staircase, plus one dominated point: 1*3 + 1*2 + 1*1.
    points = np.array([[1.0, 3.0], [2.0, 2.0], [3.0, 1.0], [1.0, 1.0]])
    assert hypervolume(points, [0.0, 0.0]) == pytest.approx(6.0)


def test_three_objectives_inclusion_exclusion():
    # Three boxes of volume 2, each pair overlapping in the unit cube, all three too: 6 - 3 + 1.
    points = np.array([[2.0, 1.0, 1.0], [1.0, 2.0, 1.0], [1.0, 1.0, 2.0]])
    assert hypervolume(points, np.zeros(3)) == pytest.approx(4.0)


def test_points_not_dominating_reference_contribute_nothing():
    points = np.array([[1.0, 3.0], [-1.0, 5.0], [0.5, 0.2]])
    assert hypervolume(points, [0.0, 0.0]) == pytest.approx(3.0 + 0.0)
    assert hypervolume(points, [0.5, 0.5]) == pytest.approx(0.5 * 2.5)
    assert hypervolume(points[1:2], [0.0, 0.0]) == 0.0
    assert hypervolume(np.zeros((0, 2)), [0.0, 0.0]) == 0.0


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="ref_point"):
        hypervolume(np.ones((2, 2)), [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="NaN"):
        hypervolume(np.array([[np.nan, 1.0]]), [0.0, 0.0])
