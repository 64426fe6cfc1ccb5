"""hypervolume leaves the caller's array untouched (moocore may negate large inputs in place)."""

import numpy as np

from sb3_prmorl.metrics import hypervolume


def test_large_input_not_mutated():
    rng = np.random.default_rng(0)
    points = rng.uniform(1.0, 100.0, size=(1000, 2))
    original = points.copy()
    value = hypervolume(points, [0.0, 0.0])
    np.testing.assert_array_equal(points, original)
    assert value > 0
    # A second call on the same array gives the same answer.
    assert hypervolume(points, [0.0, 0.0]) == value
