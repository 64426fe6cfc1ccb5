"""time_to_b.py's median counts a seed that never reached B as the slowest, and waits for every seed."""

from __future__ import annotations

import pytest
from time_to_b import median_seconds_to_b


def _runs(*seconds):
    return [{"seed": seed, "seconds_to_b": value} for seed, value in enumerate(seconds)]


@pytest.mark.parametrize(
    ("seconds", "n_seeds", "expected"),
    [
        ((1060.0, None, 1104.0), 3, 1104.0),  # the unreached seed is the slowest: the median is the other slow one
        ((1060.0, 900.0, 1104.0), 3, 1060.0),
        ((None, 900.0, None), 3, None),  # the median seed never reached B
        ((100.0, None), 2, None),  # an even count averages the middle two, one of them unreached
        ((100.0, 300.0), 2, 200.0),
        ((1060.0, 1104.0), 3, None),  # a seed still to run
    ],
)
def test_median_seconds_to_b(seconds, n_seeds, expected):
    assert median_seconds_to_b(_runs(*seconds), n_seeds) == expected
