"""A short learn on a small dataset runs for each policy, and the critic loss falls."""

import csv

import pytest
from stable_baselines3.common.logger import configure

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


@pytest.mark.parametrize("policy", ["MSEPolicy", "CVAEPolicy", "DiffusionPolicy"])
def test_critic_loss_falls(policy, tmp_path):
    model = PRMORL(
        policy,
        dataset=tradeoff_dataset(n_trajectories=500),
        batch_size=64,
        seed=0,
        policy_kwargs=small_policy_kwargs(policy),
        n_action_candidates=4,
    )
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(300, log_interval=50)
    with open(tmp_path / "progress.csv") as file:
        rows = list(csv.DictReader(file))
    losses = [float(row["train/critic_loss"]) for row in rows]
    assert len(losses) == 6
    assert all(key in rows[-1] for key in ("train/actor_loss", "train/bc_loss", "train/lambda", "train/learning_rate"))
    assert losses[-1] < 0.5 * losses[0], losses
