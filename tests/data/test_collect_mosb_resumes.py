"""A MOSB collection cut off mid-run resumes from its checkpoint and writes the same files as one that never stopped."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import torch

import sb3_prmorl.data.mosb as mosb
from sb3_prmorl.data.mosb import SACRecipe, collect_mosb_datasets
from sb3_prmorl.data.sac_run_state import load_run_state

TINY_SAC = {"learning_starts": 100, "batch_size": 32, "policy_kwargs": {"net_arch": [32, 32]}}
# 400 medium steps (evaluated and saved every 200), 100-step rollouts, the expert trained on to 800 steps; the
# 70-step episodes make every cut fall inside an episode.
RECIPE = SACRecipe(
    train_timesteps=400,
    n_steps=100,
    expert_timesteps=800,
    target_return=1e9,
    eval_every=200,
    sac_kwargs=TINY_SAC,
    env_kwargs={"max_episode_steps": 70},
)


class Cut(Exception):
    """Stands for the process being killed right after a checkpoint was written."""


def _arrays(path):
    with h5py.File(path) as file:
        found = {}
        file.visititems(lambda name, item: found.update({name: item[()]}) if isinstance(item, h5py.Dataset) else None)
        return found, dict(file.attrs)


def _cut_after(monkeypatch, n_saves):
    saves = []
    save = mosb.save_run_state

    def save_then_cut(path, state):
        save(path, state)
        saves.append(path)
        if len(saves) == n_saves:
            raise Cut

    monkeypatch.setattr(mosb, "save_run_state", save_then_cut)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("whole")
    return collect_mosb_datasets("MOSB-HalfCheetah-v5", folder, recipe=RECIPE)


# Saves 1 and 2 fall in the medium training (at 200 and 400 steps), 3 after the medium rollouts, 4 and 5 in the
# expert's (at 600 and 800), whose checkpoints carry the medium rollouts on.
@pytest.mark.parametrize("n_saves", [1, 4])
def test_a_cut_run_resumes_to_the_same_files(tmp_path, monkeypatch, uninterrupted, n_saves):
    checkpoint = tmp_path / "run.pt"
    with monkeypatch.context() as patch:
        _cut_after(patch, n_saves)
        with pytest.raises(Cut):
            collect_mosb_datasets("MOSB-HalfCheetah-v5", tmp_path, recipe=RECIPE, checkpoint=checkpoint)
    assert checkpoint.exists() and not list(tmp_path.glob("*.hdf5"))
    # Another process: every global generator starts elsewhere, so only the checkpoint can make the data agree.
    torch.manual_seed(123)
    np.random.seed(123)
    resumed = collect_mosb_datasets("MOSB-HalfCheetah-v5", tmp_path, recipe=RECIPE, checkpoint=checkpoint)
    assert not checkpoint.exists()
    for kind, path in uninterrupted.items():
        expected, expected_attrs = _arrays(path)
        found, found_attrs = _arrays(resumed[kind])
        assert sorted(found) == sorted(expected)
        for name in expected:
            np.testing.assert_array_equal(found[name], expected[name], err_msg=f"{kind}: {name}")
        for attribute in ("train_timesteps", "evaluations", "expert_timesteps"):
            assert str(found_attrs.get(attribute)) == str(expected_attrs.get(attribute)), attribute


def test_a_checkpoint_of_another_recipe_is_refused(tmp_path, monkeypatch):
    checkpoint = tmp_path / "run.pt"
    with monkeypatch.context() as patch:
        _cut_after(patch, 1)
        with pytest.raises(Cut):
            collect_mosb_datasets("MOSB-HalfCheetah-v5", tmp_path, ("medium",), recipe=RECIPE, checkpoint=checkpoint)
    other = SACRecipe(**{**RECIPE.__dict__, "seed": 1})
    with pytest.raises(ValueError, match=r"run.pt: checkpoint of another collection \(seed 0 there, 1 here\)"):
        collect_mosb_datasets("MOSB-HalfCheetah-v5", tmp_path, ("medium",), recipe=other, checkpoint=checkpoint)
    with pytest.raises(ValueError, match="kinds"):
        collect_mosb_datasets("MOSB-HalfCheetah-v5", tmp_path, ("medium-replay",), recipe=RECIPE, checkpoint=checkpoint)
    assert checkpoint.exists()  # refused, not consumed


def test_a_file_that_is_no_run_state_is_refused_without_unpickling_it(tmp_path):
    import pickle

    class Payload:
        def __reduce__(self):
            return (exec, ("raise SystemExit('ran')",))

    path = tmp_path / "run.pt"
    path.write_bytes(pickle.dumps({"format": 1, "x": Payload()}, protocol=2))
    with pytest.raises(ValueError, match="run.pt: not a SAC run state"):
        load_run_state(path)
    torch.save({"format": 99}, path)
    with pytest.raises(ValueError, match="run state format 99"):
        load_run_state(path)


def test_schedules_that_would_restart_at_each_evaluation_are_refused(tmp_path):
    for sac_kwargs in ({"learning_rate": lambda progress: 3e-4 * progress}, {"action_noise": object()}):
        recipe = SACRecipe(train_timesteps=10, sac_kwargs=sac_kwargs)
        with pytest.raises(ValueError, match="constant learning_rate and no action_noise"):
            collect_mosb_datasets("MOSB-HalfCheetah-v5", tmp_path, ("medium",), recipe=recipe)
