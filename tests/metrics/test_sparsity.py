"""Sparsity is computed on the non-dominated points, per objective after sorting, as the paper defines it."""

import numpy as np
import pytest

from sb3_prmorl.metrics import sparsity


def test_two_objectives_ignores_dominated_points():
    # Front (1,3), (2,2), (3,1): gaps 1, 1 on each objective -> (2 + 2) / (3 - 1).
    points = np.array([[3.0, 1.0], [1.0, 3.0], [2.0, 2.0], [1.0, 1.0]])
    assert sparsity(points) == pytest.approx(2.0)


def test_uneven_gaps():
    # Front (0,4), (1,3), (4,0): objective 0 gaps 1, 3; objective 1 gaps 3, 1 -> (10 + 10) / 2.
    points = np.array([[0.0, 4.0], [1.0, 3.0], [4.0, 0.0]])
    assert sparsity(points) == pytest.approx(10.0)


def test_three_objectives():
    # Every objective sorts to (1, 1, 2): one gap of 1 each -> 3 / (3 - 1).
    points = np.array([[2.0, 1.0, 1.0], [1.0, 2.0, 1.0], [1.0, 1.0, 2.0]])
    assert sparsity(points) == pytest.approx(1.5)


def test_fewer_than_two_front_points_is_zero():
    assert sparsity(np.array([[1.0, 2.0]])) == 0.0
    assert sparsity(np.array([[2.0, 2.0], [1.0, 1.0]])) == 0.0
    assert sparsity(np.zeros((0, 2))) == 0.0
