"""The embedded default dataset ships in the package and loads by name, with its provenance."""

from __future__ import annotations

import numpy as np

from sb3_prmorl.data.loading import EMBEDDED_DATASET_NAME, embedded_dataset_path, load_dataset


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
