"""The project's HDF5 file round-trips every field, is versioned, and is written atomically."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from sb3_prmorl.data import DatasetError
from sb3_prmorl.data.hdf5 import FORMAT_VERSION, load_hdf5, save_dataset
from tests._data_helpers import assert_same_data, random_dataset


@pytest.mark.parametrize("compression", ["gzip", "lzf", None])
@pytest.mark.parametrize("with_preferences", [True, False])
def test_round_trip(tmp_path, compression, with_preferences):
    dataset = random_dataset(with_preferences=with_preferences)
    dataset.metadata["numpy_value"] = np.float32(0.25)
    dataset.action_low = np.array([-2.0, -1.0], dtype=np.float32)
    path = save_dataset(dataset, tmp_path / "data.h5", compression=compression)
    loaded = load_hdf5(path)
    assert_same_data(dataset, loaded)
    assert loaded.env_id == "MO-Toy-v0"
    assert loaded.metadata == {"made_by": "random_dataset", "seed": 0, "numpy_value": 0.25}
    with h5py.File(path) as file:
        assert file.attrs["format"] == "sb3-prmorl" and file.attrs["format_version"] == FORMAT_VERSION
    assert [p.name for p in tmp_path.iterdir()] == ["data.h5"]


def test_interrupted_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = save_dataset(random_dataset(), tmp_path / "data.h5")
    before = path.read_bytes()
    create = h5py.Group.create_dataset
    calls = []

    def fail_on_third(self, name, *args, **kwargs):
        calls.append(name)
        if len(calls) == 3:
            raise KeyboardInterrupt  # an interruption half-way through the file
        return create(self, name, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", fail_on_third)
    with pytest.raises(KeyboardInterrupt):
        save_dataset(random_dataset(seed=1), path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["data.h5"]


def test_newer_format_version_is_refused(tmp_path):
    path = save_dataset(random_dataset(), tmp_path / "data.h5")
    with h5py.File(path, "a") as file:
        file.attrs["format_version"] = FORMAT_VERSION + 1
    with pytest.raises(DatasetError, match="format_version"):
        load_hdf5(path)


def test_shifted_next_observations_are_stored_once_per_trajectory(tmp_path):
    dataset = random_dataset(lengths=(5, 1, 7))
    ends = np.cumsum(dataset.trajectory_lengths) - 1
    inner = np.setdiff1d(np.arange(dataset.n_transitions), ends)
    dataset.next_observations[inner] = dataset.observations[inner + 1]
    path = save_dataset(dataset, tmp_path / "data.h5")
    with h5py.File(path) as file:
        assert "next_observations" not in file and file["next_observations_last"].shape == (3, 3)
        assert file.attrs["next_observations_layout"] == "shifted"
    assert_same_data(dataset, load_hdf5(path))
