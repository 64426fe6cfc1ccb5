"""The critic target on a hand-computed batch: next states, the pessimistic member per sample, timeouts bootstrap."""

import numpy as np
import torch as th
from torch import nn

from sb3_prmorl import PRMORL
from sb3_prmorl.data import MODataset
from sb3_prmorl.toy import small_policy_kwargs

GAMMA = 0.9


class StateCritic(nn.Module):
    """Two target members whose value vectors depend only on the (normalised) state part of their input."""

    def forward(self, inputs: th.Tensor, members: slice = slice(None), detach_params: bool = False) -> th.Tensor:
        state = inputs[:, :2]
        return th.stack((state, 2.0 * state.flip(1) + 0.5))[members]


def two_trajectory_dataset() -> MODataset:
    """Trajectory A ends in a terminal state (row 1), trajectory B at a time limit (row 3)."""
    return MODataset(
        observations=[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [0.0, 2.0]],
        actions=[[0.1], [-0.2], [0.3], [0.0]],
        rewards=[[1.0, 2.0], [0.5, -1.0], [3.0, 0.0], [-2.0, 1.5]],
        next_observations=[[1.0, 1.0], [3.0, -1.0], [0.0, 2.0], [-2.0, 4.0]],
        terminals=[False, True, False, False],
        timeouts=[False, False, False, True],
        trajectory_lengths=[2, 2],
    )


def test_target_by_hand():
    dataset = two_trajectory_dataset()
    model = PRMORL("MSEPolicy", dataset=dataset, gamma=GAMMA, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    model.critic_target = model.policy.critic_target = StateCritic()
    preferences = th.tensor([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0], [0.3, 0.7]])
    # The buffer's own batch of the four transitions (its dones included), at fixed preferences.
    batch = model.replay_buffer.gather(th.arange(4))._replace(preferences=preferences, bc_weights=th.full((4, 1), 0.5))
    with th.no_grad():
        target = model._critic_target(batch)

    mean, std = model.policy.obs_mean.numpy(), model.policy.obs_std.numpy()
    next_states = (dataset.next_observations - mean) / std
    members = np.stack((next_states, 2.0 * next_states[:, ::-1] + 0.5))  # (member, sample, objective)
    utilities = (members * preferences.numpy()).sum(axis=2)
    pessimistic = utilities.argmin(axis=0)
    assert set(pessimistic[[0, 2, 3]]) == {0, 1}, "the batch should exercise both members where they bootstrap"
    assert np.all(np.abs(utilities[0] - utilities[1]) > 0.1), "argmin and argmax must differ on every sample"
    next_value = members[pessimistic, np.arange(4)]
    not_terminal = np.array([1.0, 0.0, 1.0, 1.0])  # the timeout (row 3) bootstraps; the terminal (row 1) does not
    expected = dataset.rewards + GAMMA * not_terminal[:, None] * next_value
    np.testing.assert_allclose(target.numpy(), expected, rtol=1e-6, atol=1e-6)
