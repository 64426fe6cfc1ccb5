"""Returns to go: MORvS's per-step return over the steps left, and the discounted returns lambda can take."""

import numpy as np

from sb3_prmorl.baselines import per_step_returns_to_go
from sb3_prmorl.buffers import discounted_returns_to_go
from sb3_prmorl.data import MODataset


def fall_then_time_limit() -> MODataset:
    """Two trajectories of two objectives: three steps that end in a fall, then two that end at a time limit."""
    return MODataset(
        observations=np.zeros((5, 1)),
        actions=np.zeros((5, 1)),
        rewards=np.array([[1.0, 0.0], [2.0, 1.0], [3.0, 2.0], [10.0, -4.0], [6.0, 8.0]]),
        next_observations=np.zeros((5, 1)),
        terminals=[0, 0, 1, 0, 0],
        timeouts=[0, 0, 0, 0, 1],
        trajectory_lengths=[3, 2],
    )


def test_per_step_returns_to_go_by_hand():
    dataset = fall_then_time_limit()
    expected = np.array([[6 / 3, 3 / 3], [5 / 2, 3 / 2], [3.0, 2.0], [16 / 2, 4 / 2], [6.0, 8.0]])
    np.testing.assert_allclose(per_step_returns_to_go(dataset), expected)


def test_discounted_returns_stop_at_a_fall_and_go_on_past_a_time_limit():
    dataset = fall_then_time_limit()
    gamma = 0.5
    # Past the time limit, the second trajectory's mean reward (8, 2) for ever: (8, 2) / (1 - 0.5) = (16, 4).
    tail = np.array([16.0, 4.0])
    expected = np.array(
        [
            [1 + 0.5 * 2 + 0.25 * 3, 0 + 0.5 * 1 + 0.25 * 2],
            [2 + 0.5 * 3, 1 + 0.5 * 2],
            [3.0, 2.0],
            [10 + 0.5 * 6 + 0.25 * tail[0], -4 + 0.5 * 8 + 0.25 * tail[1]],
            [6 + 0.5 * tail[0], 8 + 0.5 * tail[1]],
        ]
    )
    np.testing.assert_allclose(discounted_returns_to_go(dataset, gamma), expected)
    # Undiscounted, nothing is added past the time limit: the plain sums of the rewards left.
    np.testing.assert_allclose(
        discounted_returns_to_go(dataset, 1.0), [[6.0, 3.0], [5.0, 3.0], [3.0, 2.0], [16.0, 4.0], [6.0, 8.0]]
    )
