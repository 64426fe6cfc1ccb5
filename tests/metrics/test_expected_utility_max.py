"""EUM (mean over preferences of the front's best w . v) and the maximum utility loss, against hand-computed values."""

import numpy as np
import pytest

from sb3_prmorl.evaluation import ParetoFrontResult
from sb3_prmorl.metrics import expected_utility_max, maximum_utility_loss

PREFERENCES = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]])
# w . v of A, B, C at (1, 0): 4, 3, 0; at (0.5, 0.5): 2, 3, 2.5; at (0, 1): 0, 3, 5. Best: 4, 3, 5.
FRONT = np.array([[4.0, 0.0], [3.0, 3.0], [0.0, 5.0]])


def test_expected_utility_max():
    assert expected_utility_max(PREFERENCES, FRONT) == pytest.approx((4.0 + 3.0 + 5.0) / 3)
    # A dominated point changes nothing; one more preference, (0.25, 0.75): A 1, B 3, C 3.75, best 3.75.
    points = np.vstack((FRONT, [[1.0, 1.0]]))
    preferences = np.vstack((PREFERENCES, [[0.25, 0.75]]))
    assert expected_utility_max(preferences, points) == pytest.approx((4.0 + 3.0 + 5.0 + 3.75) / 4)


def test_maximum_utility_loss():
    # Reference (5, 1), (2, 2): best 5 at (1, 0), 3 at (0.5, 0.5), 2 at (0, 1); losses 5 - 4, 3 - 3, 2 - 5.
    assert maximum_utility_loss(PREFERENCES, FRONT, np.array([[5.0, 1.0], [2.0, 2.0]])) == pytest.approx(1.0)
    # Reference (3, 0): best 3, 1.5, 0; losses -1, -1.5, -5: the front beats it everywhere.
    assert maximum_utility_loss(PREFERENCES, FRONT, np.array([[3.0, 0.0]])) == pytest.approx(-1.0)
    assert maximum_utility_loss(PREFERENCES, FRONT, FRONT) == 0.0


def test_pareto_front_result_eu_and_eum_differ():
    # The policy reaches B at (1, 0), A at (0.5, 0.5) and C at (0, 1): EU = (3 + 2 + 5) / 3, EUM = (4 + 3 + 5) / 3.
    returns = np.array([[3.0, 3.0], [4.0, 0.0], [0.0, 5.0]])
    result = ParetoFrontResult.from_returns(PREFERENCES, returns[:, None, :], np.full(3, 0.5))
    assert result.expected_utility == pytest.approx(10.0 / 3)
    assert result.expected_utility_max == pytest.approx(4.0)
    assert result.maximum_utility_loss(np.array([[5.0, 1.0], [2.0, 2.0]])) == pytest.approx(1.0)


def test_shapes_are_checked():
    with pytest.raises(ValueError, match="reference_points must have shape"):
        maximum_utility_loss(PREFERENCES, FRONT, np.ones((2, 3)))
    with pytest.raises(ValueError, match="points must have shape"):
        expected_utility_max(PREFERENCES, np.empty((0, 2)))
