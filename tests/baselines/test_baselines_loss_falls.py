"""A short learn of each baseline logs its losses, and the main one falls."""

import csv

import pytest
from stable_baselines3.common.logger import configure

from tests._baseline_helpers import make_baseline

#: The loss that must fall, and further keys that each baseline logs.
LOGGED = {
    "BCP": ("train/bc_loss", ()),
    "MORvS": ("train/bc_loss", ()),
    "MOCQL": ("train/td_loss", ("train/critic_loss", "train/cql_penalty", "train/actor_loss", "train/ent_coef")),
}


@pytest.mark.parametrize("name", list(LOGGED))
def test_loss_falls(name, tmp_path):
    model = make_baseline(name, n_trajectories=500)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(200, log_interval=50)
    with open(tmp_path / "progress.csv") as file:
        rows = list(csv.DictReader(file))
    key, others = LOGGED[name]
    losses = [float(row[key]) for row in rows]
    assert len(losses) == 4
    assert all(other in rows[-1] for other in (*others, "train/learning_rate", "train/n_updates"))
    assert losses[-1] < 0.5 * losses[0], losses
