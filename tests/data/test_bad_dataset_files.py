"""A damaged, misshapen or missing dataset file is one clear error naming the file, from the API and the CLI."""

from __future__ import annotations

import pickle
import shutil

import h5py
import numpy as np
import pytest

from sb3_prmorl.data import DatasetError
from sb3_prmorl.data.d4morl import save_d4morl
from sb3_prmorl.data.hdf5 import save_dataset
from sb3_prmorl.data.loading import load_dataset
from tests._data_helpers import random_dataset
from tests._hostile_files import RunsCommand, assert_api_error, assert_cli_error, truncated_copy


@pytest.fixture(scope="module")
def good_h5(tmp_path_factory):
    # Large enough for several compressed chunks per array.
    dataset = random_dataset(lengths=(400, 300, 500), obs_dim=6)
    return save_dataset(dataset, tmp_path_factory.mktemp("good") / "good.h5")


def flipped_copy(good, output):
    """A copy whose bytes in the middle of one compressed chunk of 'observations' are inverted."""
    shutil.copy(good, output)
    with h5py.File(good) as file:
        assert file["observations"].compression == "gzip"
        chunk = file["observations"].id.get_chunk_info(1)
    middle = chunk.byte_offset + chunk.size // 2
    with open(output, "r+b") as file:
        file.seek(middle)
        content = file.read(32)
        file.seek(middle)
        file.write(bytes(b ^ 0xFF for b in content))
    with h5py.File(output) as file:  # still opens: the damage shows only when the chunk is read
        assert "observations" in file
    return output


def wrong_layout_pickle(output):
    """A D4MORL-like pickle of one dict of arrays instead of a list of trajectory dicts."""
    save_d4morl(random_dataset(), output)
    trajectories = pickle.loads(output.read_bytes())
    output.write_bytes(pickle.dumps({key: value for key, value in trajectories[0].items()}))
    return output


def edited_pickle(output, edit):
    """A D4MORL pickle of :func:`random_dataset` whose list of trajectory dicts went through ``edit``."""
    save_d4morl(random_dataset(), output)
    trajectories = pickle.loads(output.read_bytes())
    edit(trajectories)
    output.write_bytes(pickle.dumps(trajectories))
    return output


def text_observations(trajectories):
    trajectories[1]["observations"] = [["a", "b", "c"]] * len(trajectories[1]["observations"])


def wider_observations(trajectories):
    for key in ("observations", "next_observations"):
        trajectories[2][key] = np.zeros((len(trajectories[2][key]), 4))


CASES = {
    "truncated HDF5": (lambda good, tmp: truncated_copy(good, tmp / "cut.h5"), "cut.h5: the HDF5 file is truncated"),
    "flipped bytes": (
        lambda good, tmp: flipped_copy(good, tmp / "flipped.h5"),
        "flipped.h5: key 'observations' cannot be read, the file is corrupt",
    ),
    "D4MORL wrong layout": (
        lambda good, tmp: wrong_layout_pickle(tmp / "layout.pkl"),
        "layout.pkl: expected a list of trajectory dicts, got dict",
    ),
    "D4MORL text arrays": (
        lambda good, tmp: edited_pickle(tmp / "text.pkl", text_observations),
        "text.pkl: trajectory 1: 'observations' must be a numeric array",
    ),
    "D4MORL ragged widths": (
        lambda good, tmp: edited_pickle(tmp / "ragged.pkl", wider_observations),
        "ragged.pkl: 'observations' cannot be joined into one array",
    ),
    "truncated pickle": (
        lambda good, tmp: truncated_copy(wrong_layout_pickle(tmp / "whole.pkl"), tmp / "half.pkl"),
        "half.pkl: not a readable pickle",
    ),
    "missing file": (lambda good, tmp: tmp / "missing.h5", "missing.h5: no such file"),
    "directory": (lambda good, tmp: tmp, "is a directory, not a dataset file"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_api_raises_one_dataset_error(case, good_h5, tmp_path):
    make, expected = CASES[case]
    assert_api_error(load_dataset, make(good_h5, tmp_path), DatasetError, expected)


@pytest.mark.parametrize("case", list(CASES))
def test_cli_prints_one_line_and_exits_2(case, good_h5, tmp_path, capsys):
    make, expected = CASES[case]
    path = str(make(good_h5, tmp_path))
    assert_cli_error(capsys, ["info", path], expected)
    assert_cli_error(capsys, ["--no-progress", "train", "--dataset", path, "--steps", "1"], expected)


def test_pickle_that_runs_a_command_is_refused(tmp_path, capsys):
    marker = tmp_path / "ran"
    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps([RunsCommand(marker)]))
    with pytest.raises(ValueError, match=r"evil.pkl: refusing to load the global '(posix|os|nt)\.system'"):
        load_dataset(path)
    assert_cli_error(capsys, ["info", str(path)], "evil.pkl: refusing to load the global")
    assert not marker.exists()


def test_the_good_file_loads(good_h5):
    assert load_dataset(good_h5).n_transitions == 1200
