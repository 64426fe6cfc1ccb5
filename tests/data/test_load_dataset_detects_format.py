"""load_dataset picks the reader from the file's content, and names the file it cannot read."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from sb3_prmorl.data import DatasetError
from sb3_prmorl.data.d4morl import save_d4morl
from sb3_prmorl.data.hdf5 import save_dataset
from sb3_prmorl.data.loading import detect_format, load_dataset
from tests._data_helpers import assert_same_data, random_dataset, random_halfcheetah_d4rl


def test_own_hdf5_and_d4morl_pickle_whatever_the_extension(tmp_path):
    dataset = random_dataset()
    own = save_dataset(dataset, tmp_path / "data.bin")
    pickle_file = save_d4morl(dataset, tmp_path / "data.dat")
    assert detect_format(own) == "sb3-prmorl"
    assert detect_format(pickle_file) == "d4morl"
    assert_same_data(dataset, load_dataset(own, n_objectives=2))
    assert_same_data(dataset, load_dataset(pickle_file, env_id="MO-Toy-v0", n_objectives=2))


def test_d4rl_hdf5(tmp_path):
    path = random_halfcheetah_d4rl(tmp_path / "halfcheetah-medium-v2.hdf5", n=8, episode_length=8)
    assert detect_format(path) == "d4rl"
    dataset = load_dataset(path, env_id="HalfCheetah-v5")
    assert dataset.n_objectives == 2 and dataset.env_id == "HalfCheetah-v5"
    # Without an env id, the step length comes from D4RL's file name.
    assert load_dataset(path).metadata["dt"] == 0.05


def test_unknown_formats_name_the_file(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(DatasetError, match="notes.txt: unknown dataset format"):
        load_dataset(text)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as file:
        file["x"] = np.zeros(3)
    with pytest.raises(DatasetError, match=r"other.h5: an HDF5 file of unknown layout \(root keys \['x'\]\)"):
        load_dataset(other)
    with pytest.raises(DatasetError, match="missing.h5: no such file"):
        load_dataset(tmp_path / "missing.h5")
