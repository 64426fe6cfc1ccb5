"""The embedded default dataset ships in the package and loads by name, with its provenance."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_prmorl.data.dataset import DatasetError
from sb3_prmorl.data.loading import EMBEDDED_DATASET_NAME, EMBEDDED_DATASETS, embedded_dataset_path, load_dataset
from sb3_prmorl.settings_from_data import data_kind


def test_embedded_dataset_loads_by_name():
    path = embedded_dataset_path()
    assert path.is_file() and path.stat().st_size < 5 * 1024 * 1024
    dataset = load_dataset("embedded")
    assert dataset.env_id == "MO-HalfCheetah-v2" and dataset.n_objectives == 2
    assert 200 <= dataset.n_trajectories <= 300
    assert dataset.behaviour_preferences is not None
    assert dataset.metadata["quality"] == "amateur"
    assert dataset.metadata["collector"].endswith("collect_d4morl")
    assert load_dataset(EMBEDDED_DATASET_NAME).n_transitions == dataset.n_transitions
    # Run and energy objectives of HalfCheetah are positive per step (vx + 1 > 0 unless running backwards).
    assert np.all(dataset.trajectory_returns() > 0)


def test_embedded_datasets_load_by_name_and_kind():
    mosb = load_dataset("embedded:mosb-halfcheetah-medium")
    assert mosb.env_id == "MOSB-HalfCheetah-v5" and mosb.n_objectives == 2
    assert (mosb.n_trajectories, mosb.n_transitions) == (20, 20_000)
    assert mosb.metadata["purpose"].endswith("load_dataset('embedded:mosb-halfcheetah-medium'))")
    # The main job's data hold one behaviour preference, the tests' data many.
    assert data_kind(mosb.trajectory_returns())[0] == "single-preference"
    d4morl = load_dataset("embedded:d4morl-halfcheetah-amateur")
    assert data_kind(d4morl.trajectory_returns())[0] == "multi-preference"
    assert d4morl.n_transitions == load_dataset("embedded").n_transitions
    for name in EMBEDDED_DATASETS:
        assert embedded_dataset_path(name).stat().st_size < 5 * 1024 * 1024


def test_an_unknown_embedded_name_is_refused_by_name():
    with pytest.raises(DatasetError, match=r"embedded:nope: no such embedded dataset; there are \['d4morl-"):
        load_dataset("embedded:nope")
