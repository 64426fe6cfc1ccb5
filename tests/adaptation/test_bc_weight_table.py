"""BCWeightTable interpolates along the 2-objective edge and within 3-objective lattice triangles, takes the nearest
point otherwise, and round-trips."""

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


def test_three_objectives_off_a_lattice_take_the_nearest_point():
    # The corners and the centre are no whole lattice (1/3 asks for 10 points of the 3-division lattice).
    table = BCWeightTable([*np.eye(3), [1 / 3, 1 / 3, 1 / 3]], [0.2, 0.5, 0.9, 0.4])
    np.testing.assert_allclose(table.lookup([[0.8, 0.1, 0.1], [0.1, 0.2, 0.7], [0.3, 0.4, 0.3]]), [0.2, 0.9, 0.4])


def test_three_objectives_on_a_lattice_interpolate_within_the_triangle():
    # The 2-division lattice: corners A, B, C and edge midpoints AB, AC, BC, with weights that no plane fits.
    a, b, c, ab, ac, bc = [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]
    table = BCWeightTable([a, b, c, ab, ac, bc], [0.2, 0.4, 0.6, 0.9, 0.1, 0.3])
    # (0.6, 0.3, 0.1) lies in the upward triangle (A, AB, AC) with barycentric weights (0.2, 0.6, 0.2):
    # 0.2 * 0.2 + 0.6 * 0.9 + 0.2 * 0.1 = 0.60. (0.3, 0.4, 0.3) lies in the downward triangle (BC, AC, AB) with
    # weights (0.4, 0.2, 0.4): 0.4 * 0.3 + 0.2 * 0.1 + 0.4 * 0.9 = 0.50. Lattice points return their own weight.
    np.testing.assert_allclose(
        table.lookup([[0.6, 0.3, 0.1], [0.3, 0.4, 0.3], [0.5, 0.5, 0.0], [0.0, 0.0, 1.0]]), [0.6, 0.5, 0.9, 0.6]
    )
    # The adaptation's own grid (any size) is a lattice: a plane is reproduced exactly everywhere.
    from sb3_prmorl.preferences import evaluation_preferences, simplex_lattice

    grid = simplex_lattice(3, 4)
    plane = BCWeightTable(grid, 0.2 + 0.5 * grid[:, 0] + 0.1 * grid[:, 1])
    queries = evaluation_preferences(3)
    np.testing.assert_allclose(plane.lookup(queries), 0.2 + 0.5 * queries[:, 0] + 0.1 * queries[:, 1], atol=1e-12)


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
