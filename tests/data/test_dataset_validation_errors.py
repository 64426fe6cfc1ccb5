"""Every validation failure on load names the file, the key and the problem."""

from __future__ import annotations

import pickle

import h5py
import numpy as np
import pytest

from sb3_prmorl.data import DatasetError
from sb3_prmorl.data.d4morl import save_d4morl
from sb3_prmorl.data.hdf5 import save_dataset
from sb3_prmorl.data.loading import load_dataset
from tests._data_helpers import random_dataset


@pytest.fixture
def h5_file(tmp_path):
    return save_dataset(random_dataset(), tmp_path / "data.h5")


def _edit(path, key, value):
    with h5py.File(path, "a") as file:
        del file[key]
        if value is not None:
            file[key] = value


def test_missing_key(h5_file):
    _edit(h5_file, "actions", None)
    with pytest.raises(DatasetError, match=r"data.h5: missing key 'actions'"):
        load_dataset(h5_file)


def test_mismatched_lengths(h5_file):
    _edit(h5_file, "rewards", np.zeros((14, 2), np.float32))
    with pytest.raises(DatasetError, match=r"data.h5: 'rewards' has 14 rows but 'observations' has 15"):
        load_dataset(h5_file)


def test_trajectory_lengths_disagree(h5_file):
    _edit(h5_file, "trajectory_lengths", np.array([5, 3, 6]))
    with pytest.raises(DatasetError, match=r"data.h5: trajectory lengths sum to 14"):
        load_dataset(h5_file)


def test_episode_end_inside_a_trajectory(h5_file):
    _edit(h5_file, "trajectory_lengths", np.array([4, 4, 7]))
    with pytest.raises(DatasetError, match=r"data.h5: 'terminals' is set at transition 4, which is not the last"):
        load_dataset(h5_file)


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_nan_or_inf(h5_file, value):
    observations = random_dataset().next_observations
    observations[6, 1] = value
    _edit(h5_file, "next_observations", observations)
    with pytest.raises(
        DatasetError, match=r"data.h5: 'next_observations' contains NaN or inf \(first at transition 6\)"
    ):
        load_dataset(h5_file)


def test_actions_outside_bounds(h5_file):
    actions = random_dataset().actions
    actions[2, 1] = 1.5
    _edit(h5_file, "actions", actions)
    with pytest.raises(DatasetError, match=r"data.h5: 'actions' outside the bounds .*transition 2, dimension 1 is 1.5"):
        load_dataset(h5_file)


def test_objective_count_differs_from_the_env(h5_file):
    with pytest.raises(DatasetError, match=r"data.h5: 'rewards' has 2 objectives but the environment has 3"):
        load_dataset(h5_file, n_objectives=3)


def test_objective_count_read_from_the_registered_env(tmp_path):
    path = save_dataset(random_dataset(n_objectives=3), tmp_path / "three.h5")
    with pytest.raises(DatasetError, match=r"three.h5: 'rewards' has 3 objectives but the environment has 2"):
        load_dataset(path, env_id="MO-HalfCheetah-v2")


def test_empty_dataset(tmp_path):
    path = tmp_path / "empty.pkl"
    path.write_bytes(pickle.dumps([]))
    with pytest.raises(DatasetError, match=r"empty.pkl: the dataset is empty"):
        load_dataset(path)


def test_d4morl_trajectory_missing_a_key(tmp_path):
    path = save_d4morl(random_dataset(), tmp_path / "data.pkl")
    with open(path, "rb") as file:
        trajectories = pickle.load(file)  # our own file, written just above
    del trajectories[1]["next_observations"]
    path.write_bytes(pickle.dumps(trajectories))
    with pytest.raises(DatasetError, match=r"data.pkl: trajectory 1 has no key 'next_observations'"):
        load_dataset(path)


def test_d4morl_list_of_the_wrong_things(tmp_path):
    path = tmp_path / "data.pkl"
    path.write_bytes(pickle.dumps([np.zeros(3)]))
    with pytest.raises(DatasetError, match=r"data.pkl: trajectory 0 is a ndarray, not a dict"):
        load_dataset(path)
