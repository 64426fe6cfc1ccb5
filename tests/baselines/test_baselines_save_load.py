"""Each baseline predicts the same actions after save/load, goes on training, and refuses another method's file."""

import numpy as np
import pytest
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.baselines import BCP, MOCQL, MORvS
from sb3_prmorl.toy import BASELINE_SETTINGS
from tests._baseline_helpers import make_baseline
from tests._core_helpers import assert_same_predictions


@pytest.mark.parametrize("name", list(BASELINE_SETTINGS))
def test_same_predictions_after_load(name, tmp_path):
    model = make_baseline(name, n_trajectories=200)
    model.learn(20)
    model.save(tmp_path / "model")
    cls = BASELINE_SETTINGS[name][0]
    loaded = cls.load(tmp_path / "model.zip")
    observations = model.dataset.observations[:16]
    preferences = np.random.default_rng(0).dirichlet(np.ones(2), size=16)
    assert_same_predictions(model, loaded, observations, preferences)
    saved_state, loaded_state = model.policy.state_dict(), loaded.policy.state_dict()
    assert saved_state.keys() == loaded_state.keys()
    for key, value in saved_state.items():
        assert th.equal(value, loaded_state[key]), key


@pytest.mark.parametrize("name", list(BASELINE_SETTINGS))
def test_training_continues_after_load(name, tmp_path):
    model = make_baseline(name, n_trajectories=200)
    model.learn(10)
    model.save(tmp_path / "model.zip")
    cls = BASELINE_SETTINGS[name][0]
    loaded = cls.load(tmp_path / "model.zip", dataset=model.dataset)
    before = [p.detach().clone() for p in loaded.actor.parameters()]
    loaded.learn(5, reset_num_timesteps=False)
    assert loaded.num_timesteps == 15
    assert any(not th.equal(a, b) for a, b in zip(before, loaded.actor.parameters(), strict=True))


def test_mocql_keeps_its_temperature(tmp_path):
    model = make_baseline("MOCQL", n_trajectories=200)
    model.learn(20)
    assert model.temperature() != pytest.approx(0.1)
    model.save(tmp_path / "model.zip")
    assert MOCQL.load(tmp_path / "model.zip").temperature() == model.temperature()
    fixed = make_baseline("MOCQL", n_trajectories=200, ent_coef=0.05)
    fixed.learn(5)
    fixed.save(tmp_path / "fixed.zip")
    assert MOCQL.load(tmp_path / "fixed.zip").temperature() == pytest.approx(0.05)


def test_files_of_other_methods_are_refused(tmp_path):
    make_baseline("BCP", n_trajectories=50).save(tmp_path / "bcp.zip")
    with pytest.raises(ValueError, match="holds a BCP model, not a PRMORL one"):
        PRMORL.load(tmp_path / "bcp.zip")
    with pytest.raises(ValueError, match="holds a BCP model, not a MORvS one"):
        MORvS.load(tmp_path / "bcp.zip")
    make_baseline("MOCQL", n_trajectories=50).save(tmp_path / "mocql.zip")
    with pytest.raises(ValueError, match="holds a MOCQL model, not a BCP one"):
        BCP.load(tmp_path / "mocql.zip")
