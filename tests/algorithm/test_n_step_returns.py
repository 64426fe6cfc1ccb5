"""n-step critic targets: the buffer sums the rewards along each trajectory, stops at its end, bootstraps through a
time limit and not through a fall, and PRMORL's target uses the discount of the steps taken."""

import numpy as np
import pytest
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.buffers import n_step_transitions
from sb3_prmorl.toy import small_policy_kwargs
from tests._data_helpers import fall_then_cut_dataset

GAMMA = 0.5


def test_two_step_transitions_by_hand():
    rewards, next_obs, terminals, discounts = n_step_transitions(fall_then_cut_dataset(), 2, GAMMA)
    first = np.array([1 + 0.5 * 2, 2 + 0.5 * 3, 3, 4 + 0.5 * 5, 5 + 0.5 * 6, 6 + 0.5 * 7, 7])
    np.testing.assert_allclose(rewards, np.stack((first, 10 * first), axis=1))
    # The state after the steps taken: one further on, except at each trajectory's last transition.
    np.testing.assert_allclose(next_obs[:, 0], [1.5, 2.5, 2.5, 4.5, 5.5, 6.5, 6.5])
    # The fall stops the bootstrap of both transitions whose steps reach it; the time limit stops none.
    assert terminals.tolist() == [False, True, True, False, False, False, False]
    np.testing.assert_allclose(discounts, [0.25, 0.25, 0.5, 0.25, 0.25, 0.25, 0.5])


def test_one_step_transitions_are_the_data():
    dataset = fall_then_cut_dataset()
    rewards, next_obs, terminals, discounts = n_step_transitions(dataset, 1, GAMMA)
    np.testing.assert_array_equal(rewards, dataset.rewards)
    np.testing.assert_array_equal(next_obs, dataset.next_observations)
    np.testing.assert_array_equal(terminals, dataset.terminals)
    np.testing.assert_allclose(discounts, GAMMA)


@pytest.mark.parametrize("n_steps", [0, -1, 1.5])
def test_a_bad_n_steps_is_refused_by_name(n_steps):
    with pytest.raises(ValueError, match="n_steps"):
        PRMORL(
            "MSEPolicy",
            dataset=fall_then_cut_dataset(),
            n_steps=n_steps,
            policy_kwargs=small_policy_kwargs("MSEPolicy"),
        )


def test_the_critic_target_bootstraps_with_the_discount_of_the_steps_taken(tmp_path):
    policy_kwargs = {**small_policy_kwargs("MSEPolicy"), "target_policy_noise": 0.0}
    model = PRMORL(
        "MSEPolicy", dataset=fall_then_cut_dataset(), gamma=GAMMA, n_steps=2, seed=0, policy_kwargs=policy_kwargs
    )
    indices = th.arange(7)
    batch = model.replay_buffer.gather(indices)
    with th.no_grad():
        target = model._critic_target(batch)
        conditions = model._conditions(batch.next_observations, batch.preferences, batch.bc_weights)
        values = model.critic_target(model.policy.critic_input(conditions, model.policy.target_actions(conditions)))
    next_value = values[(values * batch.preferences).sum(dim=-1).argmin(dim=0), indices].numpy()
    rewards, _, terminals, discounts = n_step_transitions(fall_then_cut_dataset(), 2, GAMMA)
    expected = rewards + (discounts * ~terminals)[:, None] * next_value
    np.testing.assert_allclose(target.numpy(), expected, rtol=1e-5)
    # The model file keeps n_steps, and the buffer built for it after loading uses them.
    model.save(tmp_path / "model.zip")
    loaded = PRMORL.load(tmp_path / "model.zip", dataset=fall_then_cut_dataset())
    assert loaded.n_steps == 2
    np.testing.assert_allclose(loaded.replay_buffer.discounts.flatten().numpy(), discounts)
