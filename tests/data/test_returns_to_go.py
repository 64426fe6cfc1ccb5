"""The per-step return-to-go of MORvS: each objective's future return over the steps left, per trajectory."""

import numpy as np

from sb3_prmorl.baselines import per_step_returns_to_go
from sb3_prmorl.data import MODataset


def test_per_step_returns_to_go_by_hand():
    rewards = np.array([[1.0, 0.0], [2.0, 1.0], [3.0, 2.0], [10.0, -4.0], [6.0, 8.0]])
    dataset = MODataset(
        observations=np.zeros((5, 1)),
        actions=np.zeros((5, 1)),
        rewards=rewards,
        next_observations=np.zeros((5, 1)),
        terminals=[0, 0, 1, 0, 0],
        timeouts=[0, 0, 0, 0, 1],
        trajectory_lengths=[3, 2],
    )
    expected = np.array([[6 / 3, 3 / 3], [5 / 2, 3 / 2], [3.0, 2.0], [16 / 2, 4 / 2], [6.0, 8.0]])
    np.testing.assert_allclose(per_step_returns_to_go(dataset), expected)
