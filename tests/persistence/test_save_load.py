"""save then load predicts the same actions, keeps training going, and refuses files that are not PRMORL models."""

import json
import zipfile

import numpy as np
import pytest
import torch as th
from stable_baselines3 import TD3

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset
from tests._core_helpers import assert_same_predictions


@pytest.mark.parametrize("policy", ["MSEPolicy", "CVAEPolicy", "DiffusionPolicy", "FlowPolicy"])
def test_same_predictions_after_load(policy, tmp_path):
    dataset = tradeoff_dataset(n_trajectories=200)
    model = PRMORL(policy, dataset=dataset, batch_size=32, seed=0, policy_kwargs=small_policy_kwargs(policy))
    model.learn(30)
    model.save(tmp_path / "model")
    loaded = PRMORL.load(tmp_path / "model.zip")
    observations = dataset.observations[:16]
    preferences = np.random.default_rng(0).dirichlet(np.ones(2), size=16)
    assert_same_predictions(model, loaded, observations, preferences)
    for name in ("obs_mean", "obs_std"):
        np.testing.assert_array_equal(getattr(loaded.policy, name).numpy(), getattr(model.policy, name).numpy())
    saved = json.loads(zipfile.ZipFile(tmp_path / "model.zip").read("data"))
    assert "dataset" not in saved and "replay_buffer" not in saved


def test_flow_keeps_the_euler_steps_it_was_saved_with(tmp_path):
    # Models saved before the default went from 10 Euler steps to 5 must keep their own flow.
    dataset = tradeoff_dataset(n_trajectories=50)
    small = {"critic_arch": (64, 64), "actor_kwargs": {"hidden_dim": 64}}  # the Euler steps left to n_flow_steps
    kwargs = {"batch_size": 32, "seed": 0, "policy_kwargs": small}
    model = PRMORL("FlowPolicy", dataset=dataset, n_flow_steps=10, **kwargs)
    assert PRMORL("FlowPolicy", dataset=dataset, **kwargs).actor.n_steps == 5
    model.learn(5)
    model.save(tmp_path / "model")
    loaded = PRMORL.load(tmp_path / "model.zip")
    assert loaded.n_flow_steps == 10 and loaded.actor.n_steps == 10
    conditions, noise = th.randn(8, loaded.actor.one_step[0].in_features - 2), th.randn(8, 2)
    with th.no_grad():
        th.testing.assert_close(loaded.actor.flow.sample(conditions, noise), model.actor.flow.sample(conditions, noise))


def test_training_continues_after_load(tmp_path):
    dataset = tradeoff_dataset(n_trajectories=200)
    model = PRMORL("MSEPolicy", dataset=dataset, batch_size=32, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    model.learn(10)
    model.save(tmp_path / "model.zip")
    loaded = PRMORL.load(tmp_path / "model.zip")
    with pytest.raises(RuntimeError, match="no dataset"):
        loaded.learn(5)
    loaded = PRMORL.load(tmp_path / "model.zip", dataset=dataset)
    before = [p.detach().clone() for p in loaded.critic.parameters()]
    loaded.learn(5, reset_num_timesteps=False)
    assert loaded.num_timesteps == 15
    assert any(not th.equal(a, b) for a, b in zip(before, loaded.critic.parameters(), strict=True))


def test_refuses_files_that_are_not_prmorl_models(tmp_path):
    text = tmp_path / "notes.zip"
    text.write_text("not a zip")
    with pytest.raises(ValueError, match="not a zip"):
        PRMORL.load(text)
    other = tmp_path / "other.zip"
    with zipfile.ZipFile(other, "w") as archive:
        archive.writestr("readme.txt", "hello")
    with pytest.raises(ValueError, match="no 'data'"):
        PRMORL.load(other)
    TD3("MlpPolicy", "Pendulum-v1", policy_kwargs={"net_arch": [8]}).save(tmp_path / "td3.zip")
    with pytest.raises(ValueError, match="not an sb3-prmorl model"):
        PRMORL.load(tmp_path / "td3.zip")
    with pytest.raises(FileNotFoundError):
        PRMORL.load(tmp_path / "missing.zip")


@pytest.mark.parametrize("policy", ["MSEPolicy", "DiffusionPolicy"])
def test_policy_alone_round_trips(policy, tmp_path):
    model = PRMORL(policy, dataset=tradeoff_dataset(50), seed=0, policy_kwargs=small_policy_kwargs(policy))
    model.policy.save(tmp_path / "policy.pt")
    loaded = type(model.policy).load(tmp_path / "policy.pt")
    for name, tensor in model.policy.state_dict().items():
        assert th.equal(loaded.state_dict()[name], tensor), name


def test_lambda_from_the_returns_survives_a_save_and_load(tmp_path):
    # A model that goes on training after load must take lambda from the same place.
    dataset = tradeoff_dataset(n_trajectories=50)
    kwargs = {"batch_size": 32, "seed": 0, "policy_kwargs": small_policy_kwargs("MSEPolicy")}
    PRMORL("MSEPolicy", dataset=dataset, lambda_from="returns", **kwargs).save(tmp_path / "model.zip")
    loaded = PRMORL.load(tmp_path / "model.zip", dataset=dataset)
    assert loaded.lambda_from == "returns"
    assert loaded.replay_buffer.returns_to_go is not None
    assert PRMORL("MSEPolicy", dataset=dataset, **kwargs).replay_buffer.returns_to_go is None
