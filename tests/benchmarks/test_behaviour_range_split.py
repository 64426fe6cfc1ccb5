"""The learning-curve report splits the evaluation grid at the range of the whole dataset's behaviour preferences."""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
if str(BENCHMARKS) not in sys.path:
    sys.path.insert(0, str(BENCHMARKS))

import numpy as np  # noqa: E402
from learning_curves import in_behaviour_range  # noqa: E402


def test_inside_is_the_per_objective_box_of_the_behaviour_preferences_bounds_included() -> None:
    # behaviour preferences w_1 in [0.2, 0.6] (so w_2 in [0.4, 0.8])
    dataset = SimpleNamespace(estimated_preferences=lambda: np.array([[0.2, 0.8], [0.5, 0.5], [0.6, 0.4]]))
    grid = np.array([[0.0, 1.0], [0.19, 0.81], [0.2, 0.8], [0.4, 0.6], [0.6, 0.4], [0.61, 0.39], [1.0, 0.0]])
    inside = in_behaviour_range(dataset)(grid)
    np.testing.assert_array_equal(inside, [False, False, True, True, True, False, False])
