"""The same seed and data give the same parameters after N gradient steps on CPU."""

import pytest
import torch as th

from sb3_prmorl import PRMORL
from tests._core_helpers import small_policy_kwargs, tradeoff_dataset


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
