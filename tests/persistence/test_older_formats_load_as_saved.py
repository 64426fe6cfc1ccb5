"""
A model file of an older format loads with the settings it was saved with, not with the defaults of today where
they changed since: format 1 predates ``preference_input`` (its models saw the paper's ``w_hat``), format 3 predates
the settings chosen from the data (its ``None`` eta meant the policy's D4MORL default, whatever data come later).
The files are today's, rewritten as the older formats wrote them (the version, and without the keys they lacked).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sb3_prmorl import PRMORL, MSEPolicy
from sb3_prmorl.data import MODataset
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset
from tests._core_helpers import assert_same_predictions
from tests._hostile_files import edit_model_data

#: Settings away from today's defaults, which every loaded file must keep.
SAVED = {"learning_rate": 1e-4, "lr_decay_steps": 100, "policy_delay": 3, "default_bc_weight": 0.7, "theta": 0.0}
#: The keys that each older format did not write yet.
NOT_IN_FORMAT = {
    1: ("preference_input", "lr_decay_steps", "act_within_data_preferences", "settings_from_data"),
    2: ("settings_from_data",),
    3: ("settings_from_data",),
}

OBSERVATIONS = np.random.default_rng(3).normal(size=(6, 2)).astype(np.float32)
PREFERENCES = np.random.default_rng(4).dirichlet(np.ones(2), size=6)


def _saved_model(path: Path, policy: str = "MSEPolicy", **settings: Any) -> PRMORL:
    model = PRMORL(
        policy,
        dataset=tradeoff_dataset(50),
        seed=0,
        device="cpu",
        policy_kwargs=small_policy_kwargs(policy),
        **{**SAVED, **settings},
    )
    model.save(path)
    return model


def _as_format(path: Path, version: int, output: Path, **written: Any) -> Path:
    """A copy of a model file as format ``version`` wrote it, with ``written`` as its values of those keys."""

    def edit(data: dict[str, Any]) -> None:
        for key in NOT_IN_FORMAT[version]:
            data.pop(key, None)
        data.update(written, prmorl_format_version=version)
        if version == 1:
            data["cosine_lr"] = False  # format 1's switch of a decay over each learn call (a constant rate here)

    return edit_model_data(path, edit, output)


def _single_preference_data(n_trajectories: int = 50) -> MODataset:
    """One-step trajectories of the trade-off task's spaces whose returns all point one way, (0.8, 0.2)."""
    rng = np.random.default_rng(1)
    scale = np.linspace(0.5, 1.0, n_trajectories)[:, None]
    return MODataset(
        observations=rng.normal(size=(n_trajectories, 2)),
        actions=rng.uniform(-1, 1, size=(n_trajectories, 1)),
        rewards=scale * np.array([0.8, 0.2]),
        next_observations=rng.normal(size=(n_trajectories, 2)),
        terminals=np.ones(n_trajectories, dtype=bool),
        timeouts=np.zeros(n_trajectories, dtype=bool),
        trajectory_lengths=np.ones(n_trajectories, dtype=np.int64),
    )


def _assert_keeps_saved_settings(loaded: PRMORL) -> None:
    for name, value in SAVED.items():
        assert getattr(loaded, name) == value, name


def test_format_1_acts_with_the_papers_preference_input(tmp_path: Path) -> None:
    model = _saved_model(tmp_path / "model.zip", preference_input="augmented", lr_decay_steps=None)
    old = _as_format(tmp_path / "model.zip", 1, tmp_path / "format1.zip")
    loaded = PRMORL.load(old, device="cpu")
    assert loaded.preference_input == "augmented"
    assert loaded.lr_decay_steps is None and loaded.lr_schedule(0.5) == SAVED["learning_rate"]
    assert (loaded.policy_delay, loaded.default_bc_weight, loaded.theta) == (3, 0.7, 0.0)
    assert_same_predictions(model, loaded, OBSERVATIONS, PREFERENCES)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("preference_input", ["separate", "augmented"])
def test_later_formats_keep_the_saved_preference_input(tmp_path: Path, version: int, preference_input: str) -> None:
    model = _saved_model(tmp_path / "model.zip", preference_input=preference_input)
    old = _as_format(tmp_path / "model.zip", version, tmp_path / f"format{version}.zip")
    loaded = PRMORL.load(old, device="cpu")
    assert loaded.preference_input == preference_input
    _assert_keeps_saved_settings(loaded)
    assert_same_predictions(model, loaded, OBSERVATIONS, PREFERENCES)


@pytest.mark.parametrize(("saved_eta", "expected_eta"), [(None, MSEPolicy.default_bc_scale), (7.0, 7.0)])
def test_format_3_keeps_its_eta_on_single_preference_data(
    tmp_path: Path, saved_eta: float | None, expected_eta: float
) -> None:
    _saved_model(tmp_path / "model.zip")
    old = _as_format(tmp_path / "model.zip", 3, tmp_path / "format3.zip", bc_scale=saved_eta)
    # Data that a model of today, left to choose, would train at every preference with a light eta.
    loaded = PRMORL.load(old, device="cpu", dataset=_single_preference_data())
    assert loaded.resolved_bc_scale == expected_eta
    assert loaded.theta == 0.0 and loaded.replay_buffer.theta == 0.0
    _assert_keeps_saved_settings(loaded)


def test_format_1_diffusion_acts_at_the_target_preference(tmp_path: Path) -> None:
    _saved_model(tmp_path / "model.zip", "DiffusionPolicy", act_within_data_preferences=False)
    old = _as_format(tmp_path / "model.zip", 1, tmp_path / "format1.zip")
    loaded = PRMORL.load(old, device="cpu", dataset=tradeoff_dataset(50))
    assert loaded.act_within_data_preferences is False
