"""The same seed and data give the same parameters after N gradient steps on CPU."""

import pytest
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


@pytest.mark.parametrize("policy", ["MSEPolicy", "DiffusionPolicy"])
def test_same_seed_same_parameters(policy):
    dataset = tradeoff_dataset(200)

    def train(seed):
        model = PRMORL(policy, dataset=dataset, batch_size=32, seed=seed, policy_kwargs=small_policy_kwargs(policy))
        model.learn(20)
        return model.policy.state_dict()

    first, second, other = train(3), train(3), train(4)
    assert all(th.equal(first[key], second[key]) for key in first)
    assert not all(th.equal(first[key], other[key]) for key in first)


def test_diffusion_front_reproducible_and_global_rng_untouched():
    # The Diffusion policy samples its candidates with torch's generator: an evaluation must not depend on (or
    # move) the caller's generator state.
    from sb3_prmorl import evaluate_pareto_front
    from sb3_prmorl.toy import TRADEOFF_ENV_ID

    dataset = tradeoff_dataset(100)
    model = PRMORL(
        "DiffusionPolicy",
        dataset=dataset,
        seed=0,
        n_action_candidates=4,
        policy_kwargs=small_policy_kwargs("DiffusionPolicy"),
    )
    model.learn(20)
    preferences = [[0.2, 0.8], [0.7, 0.3]]
    th.manual_seed(123)
    first = evaluate_pareto_front(model, TRADEOFF_ENV_ID, preferences, n_episodes=2, seed=5)
    after = th.rand(3)
    th.manual_seed(999)
    again = evaluate_pareto_front(model, TRADEOFF_ENV_ID, preferences, n_episodes=2, seed=5)
    assert (first.episode_returns == again.episode_returns).all()
    th.manual_seed(123)
    evaluate_pareto_front(model, TRADEOFF_ENV_ID, preferences, n_episodes=2, seed=5)
    assert th.equal(th.rand(3), after)
    other = evaluate_pareto_front(model, TRADEOFF_ENV_ID, preferences, n_episodes=2, seed=6)
    assert not (first.episode_returns == other.episode_returns).all()
