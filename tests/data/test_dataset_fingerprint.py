"""MODataset.fingerprint: the same for the same data from any file format, different after any change."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sb3_prmorl.data import MODataset
from sb3_prmorl.data.hdf5 import load_hdf5, save_dataset

#: Every array field of the dataset, read from the class, so that an array added later is covered too.
ARRAY_FIELDS = [field.name for field in dataclasses.fields(MODataset) if "ndarray" in str(field.type)]


def _with_one_value_changed(array: np.ndarray) -> np.ndarray:
    """A copy of ``array`` with one entry changed (two for integer arrays, whose sum stays the same)."""
    changed = np.array(array, copy=True)
    flat = changed.reshape(-1)
    index = min(7, flat.size - 1)
    if changed.dtype == bool:
        flat[index] = not flat[index]
    elif np.issubdtype(changed.dtype, np.integer):
        flat[0] += 1  # trajectory lengths: one step moves from the second trajectory to the first
        flat[1] -= 1
    else:
        flat[index] += 1e-3
    return changed


def test_the_same_data_read_back_have_the_same_fingerprint(embedded_dataset, tmp_path):
    path = save_dataset(embedded_dataset, tmp_path / "d.h5")
    assert load_hdf5(path).fingerprint() == embedded_dataset.fingerprint()


def test_the_dataset_class_has_the_arrays_this_test_expects():
    assert {"observations", "terminals", "timeouts", "trajectory_lengths", "behaviour_preferences"} <= set(ARRAY_FIELDS)
    assert {"action_low", "action_high"} <= set(ARRAY_FIELDS)


@pytest.mark.parametrize("name", ARRAY_FIELDS)
def test_a_changed_value_of_any_array_changes_it(embedded_dataset, name):
    array = getattr(embedded_dataset, name)
    assert isinstance(array, np.ndarray), f"the embedded data have no {name}"
    changed = dataclasses.replace(embedded_dataset, **{name: _with_one_value_changed(array)})
    assert not np.array_equal(getattr(changed, name), array)
    assert changed.fingerprint() != embedded_dataset.fingerprint()


def test_unknown_behaviour_preferences_change_it(embedded_dataset):
    unknown = dataclasses.replace(embedded_dataset, behaviour_preferences=None)
    assert unknown.fingerprint() != embedded_dataset.fingerprint()


def test_fewer_trajectories_or_another_env_change_it(embedded_dataset):
    before = embedded_dataset.fingerprint()
    fewer = embedded_dataset.select_trajectories(np.arange(embedded_dataset.n_trajectories - 1))
    assert fewer.fingerprint() != before
    relabelled = dataclasses.replace(embedded_dataset, env_id="MO-Swimmer-v2")
    assert relabelled.fingerprint() != before
