"""The Flow policy acts with one pass of its one-step policy: at z = 0 when deterministic, z ~ N(0, I) otherwise;
and training it on a small dataset lowers its behaviour-cloning loss and follows the preference."""

import csv

import numpy as np
import torch as th
from stable_baselines3.common.logger import configure

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


def test_deterministic_acts_at_zero_noise_and_stochastic_draws_it():
    model = PRMORL(
        "FlowPolicy",
        dataset=tradeoff_dataset(50),
        seed=0,
        use_bf16=False,
        policy_kwargs=small_policy_kwargs("FlowPolicy"),
    )
    # A larger output layer, so that the noise visibly moves the action.
    with th.no_grad():
        model.actor.one_step[-1].weight.mul_(20.0)
    observations, preferences = np.zeros((64, 2)), np.full((64, 2), 0.5)
    deterministic, _ = model.predict(observations, preferences, bc_weight=0.5)
    conditions = model._conditions(
        model.policy.normalize_observation(th.zeros(64, 2)), th.full((64, 2), 0.5), th.full((64,), 0.5)
    )
    with th.no_grad():
        at_zero = model.actor.one_step_actions(conditions, th.zeros(64, 1)).clamp(-1, 1).numpy()
    np.testing.assert_allclose(deterministic, at_zero, rtol=0, atol=1e-6)
    stochastic, _ = model.predict(observations, preferences, bc_weight=0.5, deterministic=False)
    assert stochastic.std() > 0.01 and np.all(np.abs(stochastic) <= 1.0)


def test_training_lowers_the_bc_loss_and_follows_the_preference(tmp_path):
    model = PRMORL(
        "FlowPolicy",
        dataset=tradeoff_dataset(300),
        batch_size=64,
        seed=0,
        policy_kwargs=small_policy_kwargs("FlowPolicy"),
    )
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(300, log_interval=50)
    with open(tmp_path / "progress.csv") as file:
        losses = [float(row["train/bc_loss"]) for row in csv.DictReader(file)]
    assert losses[-1] < 0.5 * losses[0], losses
    # The task's best action for w is w_1 - w_2.
    actions, _ = model.predict(np.zeros((3, 2)), [[0.9, 0.1], [0.5, 0.5], [0.1, 0.9]], bc_weight=0.5)
    assert actions[0, 0] > 0.3 > -0.3 > actions[2, 0], actions
