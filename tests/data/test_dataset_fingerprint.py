"""MODataset.fingerprint: the same for the same data from any file format, different after any change."""

from __future__ import annotations

import numpy as np

from sb3_prmorl.data.hdf5 import load_hdf5, save_dataset


def test_the_same_data_read_back_have_the_same_fingerprint(embedded_dataset, tmp_path):
    path = save_dataset(embedded_dataset, tmp_path / "d.h5")
    assert load_hdf5(path).fingerprint() == embedded_dataset.fingerprint()


def test_any_changed_value_changes_it(embedded_dataset):
    before = embedded_dataset.fingerprint()
    for name in ("observations", "actions", "rewards", "next_observations"):
        changed = embedded_dataset.select_trajectories(np.arange(embedded_dataset.n_trajectories))
        getattr(changed, name)[7, 0] += 1e-3
        assert changed.fingerprint() != before, name
    fewer = embedded_dataset.select_trajectories(np.arange(embedded_dataset.n_trajectories - 1))
    assert fewer.fingerprint() != before
    relabelled = embedded_dataset.select_trajectories(np.arange(embedded_dataset.n_trajectories))
    relabelled.env_id = "MO-Swimmer-v2"
    assert relabelled.fingerprint() != before
