"""BCWeightTable interpolates along the 2-objective edge, takes the nearest point otherwise, and round-trips."""

import json

import numpy as np
import pytest

from sb3_prmorl.adaptation import BCWeightTable


def test_two_objectives_interpolate_and_hold_the_ends():
    table = BCWeightTable([[0.2, 0.8], [0.6, 0.4], [1.0, 0.0]], [0.3, 0.7, 0.5])
    np.testing.assert_allclose(
        table.lookup([[0.4, 0.6], [0.8, 0.2], [0.6, 0.4], [0.0, 1.0], [1.0, 0.0]]), [0.5, 0.6, 0.7, 0.3, 0.5]
    )
    # Unnormalised input is put on the simplex first; a single preference works too.
    np.testing.assert_allclose(table.lookup([2.0, 3.0]), [0.5])


def test_three_objectives_nearest_neighbour():
    table = BCWeightTable(np.eye(3), [0.2, 0.5, 0.9])
    np.testing.assert_allclose(table.lookup([[0.8, 0.1, 0.1], [0.1, 0.2, 0.7], [0.3, 0.6, 0.1]]), [0.2, 0.9, 0.5])


def test_dict_round_trip_through_json():
    table = BCWeightTable([[0.0, 1.0], [1.0, 0.0]], [0.4, 0.8], {"method": "gradient", "history": {"mean": [[0.6]]}})
    restored = BCWeightTable.from_dict(json.loads(json.dumps(table.to_dict())))
    np.testing.assert_array_equal(restored.preferences, table.preferences)
    np.testing.assert_array_equal(restored.weights, table.weights)
    assert restored.metadata == table.metadata
    np.testing.assert_allclose(restored.lookup([0.5, 0.5]), [0.6])


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="one weight per preference"):
        BCWeightTable([[0.5, 0.5]], [0.3, 0.4])
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        BCWeightTable([[0.5, 0.5]], [1.3])
    with pytest.raises(ValueError, match="length 2"):
        BCWeightTable([[0.5, 0.5]], [0.3]).lookup([0.2, 0.3, 0.5])
    with pytest.raises(ValueError, match="missing keys"):
        BCWeightTable.from_dict({"weights": [0.3]})
