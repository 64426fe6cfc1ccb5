"""use_bf16 trains and acts under bfloat16 autocast (PRMORL and MO-CQL); parameters stay float32 and learning
still works."""

import csv

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import configure

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset
from tests._baseline_helpers import make_baseline


@pytest.mark.parametrize("policy", ["MSEPolicy", "DiffusionPolicy", "FlowPolicy"])
def test_bf16_learns(policy, tmp_path):
    model = PRMORL(
        policy,
        dataset=tradeoff_dataset(300),
        batch_size=64,
        seed=0,
        use_bf16=True,
        n_action_candidates=4,
        policy_kwargs=small_policy_kwargs(policy),
    )
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(200, log_interval=50)
    with open(tmp_path / "progress.csv") as file:
        losses = [float(row["train/critic_loss"]) for row in csv.DictReader(file)]
    assert losses[-1] < 0.5 * losses[0], losses
    assert all(p.dtype == th.float32 for p in model.policy.parameters())
    actions, _ = model.predict(np.zeros((5, 2)), [0.5, 0.5])
    assert actions.dtype == np.float32 and np.all(np.abs(actions) <= 1)


@pytest.mark.parametrize("use_bf16", [True, False])
def test_mocql_trains_under_the_chosen_precision(use_bf16, tmp_path):
    model = make_baseline("MOCQL", n_trajectories=300, use_bf16=use_bf16)
    seen = set()
    original = model.critic.forward

    def recording(inputs, *args, **kwargs):
        seen.add(th.is_autocast_enabled("cpu"))
        return original(inputs, *args, **kwargs)

    model.critic.forward = recording
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(200, log_interval=50)
    assert seen == {use_bf16}
    with open(tmp_path / "progress.csv") as file:
        losses = [float(row["train/td_loss"]) for row in csv.DictReader(file)]
    assert losses[-1] < 0.5 * losses[0], losses
    assert all(p.dtype == th.float32 for p in model.policy.parameters())


def test_diffusion_scores_candidates_in_float32():
    # bf16 scores pick almost at random among candidates whose values differ by less than bf16's step at their
    # scale; under autocast the sampling runs in bf16 but the critic must see float32.
    model = PRMORL(
        "DiffusionPolicy",
        dataset=tradeoff_dataset(100),
        seed=0,
        use_bf16=True,
        n_action_candidates=8,
        policy_kwargs=small_policy_kwargs("DiffusionPolicy"),
    )
    policy = model.policy
    seen = []
    original = policy.critic.forward

    def recording(inputs, *args, **kwargs):
        values = original(inputs, *args, **kwargs)
        seen.append((th.is_autocast_enabled("cpu"), values.dtype))
        return values

    policy.critic.forward = recording
    preferences = th.tensor([[0.5, 0.5]] * 6)
    observations = th.randn(6, model.observation_space.shape[0])
    conditions = model._conditions(observations, preferences, th.full((6,), 0.5))
    th.manual_seed(1)
    with th.no_grad(), model._autocast():
        chosen = policy.act(conditions, preferences)
    assert seen == [(False, th.float32)]
    # The same candidates scored by hand in float32 give the same choice.
    th.manual_seed(1)
    with th.no_grad():
        with model._autocast():
            candidates = policy.actor.sample(conditions.repeat_interleave(8, dim=0))
        values = original(policy.critic_input(conditions.repeat_interleave(8, dim=0), candidates))
    scores = (values * 0.5).sum(dim=-1).min(dim=0).values.view(6, 8)
    expected = candidates.view(6, 8, -1)[th.arange(6), scores.argmax(dim=1)]
    th.testing.assert_close(chosen, expected)
