"""A MOSB collection keeps its SAC policy in a small file that makes the medium data again without training."""

from __future__ import annotations

import os

import h5py
import numpy as np
import pytest
import torch

from sb3_prmorl.data.behaviour_policy import load_behaviour_policy
from sb3_prmorl.data.d4rl import load_d4rl
from sb3_prmorl.data.mosb import SACRecipe, collect_mosb, collect_mosb_datasets, rollout_mosb

TINY_SAC = {"learning_starts": 100, "batch_size": 32, "policy_kwargs": {"net_arch": [32, 32]}}
RECIPE = SACRecipe(train_timesteps=300, n_steps=150, seed=3, sac_kwargs=TINY_SAC, env_kwargs={"max_episode_steps": 60})


def _arrays(path):
    with h5py.File(path) as file:
        found = {}
        file.visititems(lambda name, item: found.update({name: item[()]}) if isinstance(item, h5py.Dataset) else None)
        return found


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    # Draws from torch's generator before the collection must not change what the policy rolls out.
    torch.rand(7)
    paths = collect_mosb_datasets("MOSB-HalfCheetah-v5", folder, ("medium", "medium-replay"), RECIPE)
    return folder, paths


def test_policy_file_rolls_out_the_runs_medium_data(collected, tmp_path):
    folder, paths = collected
    policy = folder / "MOSB-HalfCheetah-v5_medium_policy.pt"
    torch.manual_seed(12345)
    before = torch.get_rng_state()
    again = rollout_mosb(policy, tmp_path / "again.hdf5")
    # The run's generator state comes from the file, and the caller's is put back.
    assert torch.equal(torch.get_rng_state(), before)
    original, remade = _arrays(paths["medium"]), _arrays(again)
    assert sorted(original) == sorted(remade)
    for key in original:
        np.testing.assert_array_equal(remade[key], original[key], err_msg=key)
    first, second = (load_d4rl(path).metadata["file_metadata"] for path in (paths["medium"], again))
    for volatile in ("collection_seconds", "created_utc"):
        first.pop(volatile), second.pop(volatile)
    assert first == second
    assert first["behaviour_policy_sha256"] == load_behaviour_policy(policy)[1]["sha256"]
    assert first["train_timesteps"] == 300 and first["n_steps"] == 150 and first["seed"] == 3


def test_other_seed_and_length_give_other_rollouts(collected, tmp_path):
    folder, paths = collected
    path = rollout_mosb(folder / "MOSB-HalfCheetah-v5_medium_policy.pt", tmp_path / "d.hdf5", n_steps=70, seed=4)
    dataset, original = load_d4rl(path), load_d4rl(paths["medium"])
    assert dataset.n_transitions == 70 and dataset.metadata["file_metadata"]["seed"] == 4
    assert not np.array_equal(dataset.actions[:10], original.actions[:10])


def test_policy_file_records_the_run_and_acts_like_the_trained_actor(collected):
    folder, _ = collected
    model, description = load_behaviour_policy(folder / "MOSB-HalfCheetah-v5_medium_policy.pt")
    about = description["about"]
    assert description["env_id"] == "MOSB-HalfCheetah-v5" and description["env_kwargs"] == {"max_episode_steps": 60}
    assert about["stage"] == "medium" and about["train_timesteps"] == 300 and about["rollout_seed"] == 4
    assert model.actor.latent_pi[0].out_features == 32
    # Its file is small: the actor only, no critics, optimizers or buffer.
    assert os.path.getsize(folder / "MOSB-HalfCheetah-v5_medium_policy.pt") < 100_000


def test_single_kind_collection_writes_its_policy_beside_the_file(tmp_path):
    recipe = SACRecipe(train_timesteps=120, n_steps=30, sac_kwargs=TINY_SAC)
    collect_mosb("MOSB-Hopper-v5", "medium", tmp_path / "hop.hdf5", recipe)
    _, description = load_behaviour_policy(tmp_path / "hop_medium_policy.pt")
    assert description["env_id"] == "MOSB-Hopper-v5"


def test_arguments_json_cannot_hold_are_refused_before_training(tmp_path):
    recipe = SACRecipe(train_timesteps=10_000, sac_kwargs={"policy_kwargs": {"activation_fn": torch.nn.ReLU}})
    with pytest.raises(ValueError, match=r"sac_kwargs\['policy_kwargs'\].*JSON"):
        collect_mosb("MOSB-HalfCheetah-v5", "medium", tmp_path / "d.hdf5", recipe)
    assert list(tmp_path.iterdir()) == []


def test_bad_policy_files_are_refused_with_their_name(collected, tmp_path):
    folder, _ = collected
    with pytest.raises(ValueError, match="not a behaviour policy file"):
        load_behaviour_policy(folder / "MOSB-HalfCheetah-v5_medium.hdf5")
    torch.save({"format": 99}, tmp_path / "future.pt")
    with pytest.raises(ValueError, match=r"future\.pt: behaviour policy file format 99"):
        load_behaviour_policy(tmp_path / "future.pt")
    state = torch.load(folder / "MOSB-HalfCheetah-v5_medium_policy.pt", weights_only=True)
    state["policy_kwargs"] = '{"net_arch": [64, 64]}'
    torch.save(state, tmp_path / "resized.pt")
    with pytest.raises(ValueError, match=r"resized\.pt: the saved actor does not fit"):
        load_behaviour_policy(tmp_path / "resized.pt")
    state["policy_kwargs"], state["about"] = '{"net_arch": [32, 32]}', '{"stage": "expert"}'
    torch.save(state, tmp_path / "expert.pt")
    with pytest.raises(ValueError, match="'expert' stage; medium data need the medium one"):
        rollout_mosb(tmp_path / "expert.pt", tmp_path / "d.hdf5")


def test_policy_file_that_runs_code_is_refused(tmp_path):
    from tests._hostile_files import RunsCommand

    marker = tmp_path / "ran"
    torch.save({"format": 1, "actor": RunsCommand(marker)}, tmp_path / "evil.pt")
    with pytest.raises(ValueError, match="not a behaviour policy file"):
        load_behaviour_policy(tmp_path / "evil.pt")
    assert not marker.exists()
