"""Expected utility is the mean over preferences of w . R(w)."""

import numpy as np
import pytest

from sb3_prmorl.metrics import expected_utility


def test_two_objectives():
    preferences = np.array([[1.0, 0.0], [0.5, 0.5]])
    returns = np.array([[2.0, 4.0], [2.0, 4.0]])
    assert expected_utility(preferences, returns) == pytest.approx((2.0 + 3.0) / 2)


def test_three_objectives():
    preferences = np.array([[0.2, 0.3, 0.5], [0.0, 0.0, 1.0]])
    returns = np.array([[10.0, 20.0, 30.0], [1.0, 2.0, -3.0]])
    assert expected_utility(preferences, returns) == pytest.approx((2.0 + 6.0 + 15.0 - 3.0) / 2)


def test_shape_mismatch_is_named():
    with pytest.raises(ValueError, match="same shape"):
        expected_utility(np.ones((2, 2)) / 2, np.ones((3, 2)))
