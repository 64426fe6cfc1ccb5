"""A local Minari dataset with vector rewards reads back as the dataset it was made from."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from sb3_prmorl.data import DatasetError
from sb3_prmorl.data.loading import load_dataset
from tests._data_helpers import assert_same_data, random_dataset

minari = pytest.importorskip("minari", reason="minari (the [minari] extra) is not installed")


def test_round_trip_keeps_vector_rewards(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "store"))
    from sb3_prmorl.data.minari import load_minari, save_minari

    dataset = random_dataset(lengths=(4, 6, 3), obs_dim=3, act_dim=1, n_objectives=2, with_preferences=False)
    # Pendulum-v1 has a 3-D observation and a 1-D action in [-2, 2]: a registered env whose spaces fit.
    dataset.action_low, dataset.action_high = np.full(1, -2.0, np.float32), np.full(1, 2.0, np.float32)
    dataset.next_observations[:-1] = dataset.observations[1:]  # Minari keeps one observation chain per episode
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # Minari asks for an author, a description...
        save_minari(dataset, "prmorl/toy/vector-v0", env="Pendulum-v1", algorithm_name="random")
    loaded = load_minari("prmorl/toy/vector-v0")
    assert loaded.rewards.shape == (13, 2)
    assert loaded.env_id == "Pendulum-v1"
    ends = np.cumsum(dataset.trajectory_lengths) - 1
    inner = np.setdiff1d(np.arange(13), ends)
    # Within an episode the next observation is the following observation; episode ends keep their own.
    np.testing.assert_array_equal(loaded.next_observations[ends], dataset.next_observations[ends])
    np.testing.assert_array_equal(loaded.next_observations[inner], dataset.observations[inner + 1])
    loaded.next_observations = dataset.next_observations
    assert_same_data(dataset, loaded)
    assert load_dataset("minari:prmorl/toy/vector-v0").n_transitions == 13


def test_missing_dataset_is_not_downloaded(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "empty"))
    from sb3_prmorl.data.minari import load_minari

    with pytest.raises(DatasetError, match="not in the local Minari store"):
        load_minari("mujoco/halfcheetah/medium-v0")
