"""use_bf16 trains and acts under bfloat16 autocast; parameters stay float32 and learning still works."""

import csv

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import configure

from sb3_prmorl import PRMORL
from tests._core_helpers import small_policy_kwargs, tradeoff_dataset


@pytest.mark.parametrize("policy", ["MSEPolicy", "DiffusionPolicy"])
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
