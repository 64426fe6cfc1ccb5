"""ReBRAC's critic-side behaviour penalty: the buffer finds the data's action at each bootstrap state (none where
the trajectory ends), and the critic target loses ``critic_bc_scale * ||a' - a'_data||^2`` in every objective."""

import numpy as np
import pytest
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.buffers import next_data_actions
from sb3_prmorl.toy import small_policy_kwargs
from tests._data_helpers import fall_then_cut_dataset

GAMMA = 0.5


@pytest.mark.parametrize(
    ("n_steps", "rows", "exists"),
    [
        (1, [1, 2, 2, 4, 5, 6, 6], [True, True, False, True, True, True, False]),
        (2, [2, 1, 2, 5, 6, 5, 6], [True, False, False, True, True, False, False]),
    ],
)
def test_next_data_actions_by_hand(n_steps, rows, exists):
    dataset = fall_then_cut_dataset()
    actions, found = next_data_actions(dataset, n_steps)
    assert found.tolist() == exists
    # Where the trajectory goes on, the action n_steps on; elsewhere the transition's own, masked out.
    np.testing.assert_array_equal(actions, dataset.actions[rows])


def test_the_target_loses_the_penalty_on_the_distance_from_the_data_action(tmp_path):
    policy_kwargs = {**small_policy_kwargs("MSEPolicy"), "target_policy_noise": 0.0}
    model = PRMORL(
        "MSEPolicy",
        dataset=fall_then_cut_dataset(),
        gamma=GAMMA,
        critic_bc_scale=0.7,
        seed=0,
        policy_kwargs=policy_kwargs,
    )
    indices = th.arange(7)
    batch = model.replay_buffer.gather(indices)
    with th.no_grad():
        target = model._critic_target(batch).numpy()
        conditions = model._conditions(batch.next_observations, batch.preferences, batch.bc_weights)
        next_actions = model.policy.target_actions(conditions)
        values = model.critic_target(model.policy.critic_input(conditions, next_actions))
    next_value = values[(values * batch.preferences).sum(dim=-1).argmin(dim=0), indices].numpy()
    data_actions = model.replay_buffer.actions.numpy()
    distance = np.zeros(7)
    for row, following in {0: 1, 1: 2, 3: 4, 4: 5, 5: 6}.items():
        distance[row] = ((next_actions[row].numpy() - data_actions[following]) ** 2).sum()
    dataset = fall_then_cut_dataset()
    expected = dataset.rewards + (GAMMA * ~dataset.terminals)[:, None] * (next_value - 0.7 * distance[:, None])
    np.testing.assert_allclose(target, expected, rtol=1e-5)
    assert distance[[0, 1, 3, 4, 5]].min() > 0.0  # the penalty did act on every row that has a next action
    # The model file keeps the scale, and the buffer built for it after loading holds the next actions.
    model.save(tmp_path / "model.zip")
    loaded = PRMORL.load(tmp_path / "model.zip", dataset=fall_then_cut_dataset())
    assert loaded.critic_bc_scale == 0.7
    np.testing.assert_array_equal(loaded.replay_buffer.next_action_mask.flatten().numpy(), distance > 0)


def test_without_the_penalty_the_buffer_holds_no_next_actions():
    model = PRMORL("MSEPolicy", dataset=fall_then_cut_dataset(), policy_kwargs=small_policy_kwargs("MSEPolicy"))
    batch = model.replay_buffer.sample(4)
    assert model.critic_bc_scale == 0.0
    assert batch.next_actions is None and batch.next_action_mask is None


@pytest.mark.parametrize("scale", [-0.1, float("nan")])
def test_a_bad_scale_is_refused_by_name(scale):
    with pytest.raises(ValueError, match="critic_bc_scale"):
        PRMORL("MSEPolicy", dataset=fall_then_cut_dataset(), critic_bc_scale=scale)


@pytest.mark.parametrize("policy", ["MSEPolicy", "CVAEPolicy", "DiffusionPolicy", "FlowPolicy"])
def test_every_regulariser_trains_with_the_penalty(policy):
    model = PRMORL(
        policy,
        dataset=fall_then_cut_dataset(),
        critic_bc_scale=0.5,
        batch_size=4,
        seed=0,
        policy_kwargs=small_policy_kwargs(policy),
    )
    model.learn(4)
    assert np.isfinite(model.logger.name_to_value["train/critic_loss"])
