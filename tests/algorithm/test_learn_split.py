"""Training split into several learn calls is the same training as one call, learning-rate schedule included."""

import pytest
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


def _model(**kwargs):
    return PRMORL(
        "MSEPolicy",
        dataset=tradeoff_dataset(200),
        batch_size=32,
        seed=3,
        device="cpu",
        policy_kwargs=small_policy_kwargs("MSEPolicy"),
        **kwargs,
    )


@pytest.mark.parametrize("lr_decay_steps", [None, 30])
@pytest.mark.parametrize("reset_num_timesteps", [False, True])
def test_two_learn_calls_equal_one(lr_decay_steps, reset_num_timesteps):
    whole = _model(lr_decay_steps=lr_decay_steps).learn(40)
    split = _model(lr_decay_steps=lr_decay_steps).learn(20)
    split.learn(20, reset_num_timesteps=reset_num_timesteps)
    for (name, a), b in zip(whole.policy.state_dict().items(), split.policy.state_dict().values(), strict=True):
        assert th.equal(a, b), name
    assert whole.actor.optimizer.param_groups[0]["lr"] == split.actor.optimizer.param_groups[0]["lr"]


def test_cosine_decay_reaches_zero_at_the_declared_step_and_stays_there():
    model = _model(lr_decay_steps=10)
    model.learn(6)
    rate = model.critic.optimizer.param_groups[0]["lr"]
    assert 0.0 < rate < 3e-4
    model.learn(10, reset_num_timesteps=False)
    assert model.critic.optimizer.param_groups[0]["lr"] == 0.0


def test_constant_rate_by_default():
    model = _model().learn(10)
    assert model.actor.optimizer.param_groups[0]["lr"] == pytest.approx(3e-4)
