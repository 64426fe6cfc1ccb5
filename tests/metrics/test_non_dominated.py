"""The non-dominated filter uses strict Pareto dominance: duplicates of a front point all stay, dominated points go."""

import numpy as np

from sb3_prmorl.metrics import non_dominated, pareto_front


def test_duplicates_of_front_points_are_kept():
    points = np.array([[1.0, 3.0], [2.0, 2.0], [1.0, 3.0], [3.0, 1.0], [2.0, 2.0], [1.0, 1.0], [2.0, 1.0], [1.0, 2.5]])
    np.testing.assert_array_equal(non_dominated(points), [True, True, True, True, True, False, False, False])
    np.testing.assert_array_equal(pareto_front(points), [[1.0, 3.0], [1.0, 3.0], [2.0, 2.0], [2.0, 2.0], [3.0, 1.0]])


def test_equal_in_one_objective_and_worse_in_another_is_dominated():
    points = np.array([[2.0, 1.0, 5.0], [2.0, 1.0, 4.0], [2.0, 1.0, 5.0], [0.0, 9.0, 0.0]])
    np.testing.assert_array_equal(non_dominated(points), [True, False, True, True])
