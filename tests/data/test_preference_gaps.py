"""The preference-gap filter: exactly the trajectories in a band go, the bands are recorded, bad bands are refused."""

import numpy as np
import pytest

from sb3_prmorl.data import (
    DatasetError,
    MODataset,
    filter_preference_bands,
    in_preference_gaps,
    load_hdf5,
    preference_gap_variant,
    save_dataset,
)

#: The stored behaviour preference's w_1 of each of the six two-step trajectories.
W1 = np.array([0.05, 0.2, 0.35, 0.5, 0.65, 0.95])


def six_trajectories() -> MODataset:
    """Two steps each; trajectory i's stored preference is (W1[i], 1 - W1[i]) and its reward rows are i + 1."""
    n = len(W1)
    rewards = np.repeat(np.stack((W1, 1 - W1), axis=1), 2, axis=0) * np.repeat(np.arange(1, n + 1), 2)[:, None]
    return MODataset(
        observations=np.repeat(np.arange(n, dtype=np.float32), 2)[:, None],
        actions=np.zeros((2 * n, 1)),
        rewards=rewards,
        next_observations=np.zeros((2 * n, 1)),
        terminals=np.zeros(2 * n, dtype=bool),
        timeouts=np.tile([False, True], n),
        trajectory_lengths=np.full(n, 2),
        behaviour_preferences=np.stack((W1, 1 - W1), axis=1),
    )


def kept_w1(dataset: MODataset) -> list[float]:
    return dataset.behaviour_preferences[:, 0].astype(float).round(3).tolist()


def test_dropping_bands_removes_exactly_the_trajectories_inside_them():
    dataset = six_trajectories()
    gapped = filter_preference_bands(dataset, [(0.15, 0.35), (0.6, 0.7)], source="stored")
    assert kept_w1(gapped) == [0.05, 0.5, 0.95]  # 0.35 sits on a closed band's edge: dropped
    # Whole trajectories go: the kept ones' transitions are those of trajectories 0, 3 and 5.
    np.testing.assert_array_equal(gapped.observations[:, 0], [0, 0, 3, 3, 5, 5])
    assert gapped.metadata["preference_gaps"] == [
        {"bands": [[0.15, 0.35], [0.6, 0.7]], "keep": False, "objective": 0, "source": "stored",
         "trajectories_kept": 3, "trajectories_before": 6}
    ]  # fmt: skip


def test_keeping_a_band_and_the_estimated_preferences():
    narrow = filter_preference_bands(six_trajectories(), [(0.3, 0.6)], keep=True)  # estimated: R / |R|_1 = stored
    assert kept_w1(narrow) == [0.35, 0.5]
    on_energy = filter_preference_bands(six_trajectories(), [(0.3, 0.6)], keep=True, objective=1)
    assert kept_w1(on_energy) == [0.5, 0.65]


def test_filters_compose_and_the_evaluation_can_find_the_gaps():
    once = filter_preference_bands(six_trajectories(), [(0.0, 0.1)])
    twice = filter_preference_bands(once, [(0.9, 1.0)])
    assert kept_w1(twice) == [0.2, 0.35, 0.5, 0.65]
    assert len(twice.metadata["preference_gaps"]) == 2
    grid = np.stack((np.linspace(0, 1, 11), np.linspace(1, 0, 11)), axis=1)
    expected = np.isin(np.arange(11), [0, 1, 9, 10])
    np.testing.assert_array_equal(in_preference_gaps(grid, twice.metadata), expected)
    narrow = filter_preference_bands(six_trajectories(), [(0.25, 0.65)], keep=True)
    np.testing.assert_array_equal(in_preference_gaps(grid, narrow.metadata), ~np.isin(np.arange(11), [3, 4, 5, 6]))


def test_the_record_survives_a_file_round_trip(tmp_path):
    gapped = filter_preference_bands(six_trajectories(), [(0.15, 0.35)])
    save_dataset(gapped, tmp_path / "gapped.h5")
    loaded = load_hdf5(tmp_path / "gapped.h5")
    assert loaded.metadata["preference_gaps"] == gapped.metadata["preference_gaps"]
    assert kept_w1(loaded) == kept_w1(gapped)


def test_named_variants_cut_the_data_at_its_own_quantiles():
    dataset = six_trajectories()
    narrow = preference_gap_variant(dataset, "narrow", source="stored")
    low, high = narrow.metadata["preference_gaps"][0]["bands"][0]
    assert (low, high) == pytest.approx(tuple(np.quantile(W1, (0.35, 0.65))))
    assert kept_w1(narrow) == [0.35, 0.5]
    assert narrow.metadata["preference_gaps"][0]["variant"] == "narrow"
    gapped = preference_gap_variant(dataset, "gapped", source="stored")
    assert 0 < gapped.n_trajectories < dataset.n_trajectories
    with pytest.raises(ValueError, match="unknown preference-gap variant 'wide'"):
        preference_gap_variant(dataset, "wide")


@pytest.mark.parametrize(
    ("bands", "keep", "message"),
    [
        ([(0.0, 1.0)], False, r"would leave none of the 6 trajectories"),
        ([(0.7, 0.9)], True, r"keeping only the bands \[\(0.7, 0.9\)\].*span 0.050 to 0.950"),
        ([(0.6, 0.4)], False, r"band \(0.6, 0.4\) must satisfy"),
        ([(-0.1, 0.2)], False, r"band \(-0.1, 0.2\) must satisfy"),
        ([], False, "bands is empty"),
    ],
)
def test_bad_bands_are_refused_with_one_clear_error(bands, keep, message):
    with pytest.raises(ValueError, match=message):
        filter_preference_bands(six_trajectories(), bands, keep=keep, source="stored")


def test_stored_preferences_are_required_when_asked_for():
    dataset = six_trajectories()
    dataset.behaviour_preferences = None
    with pytest.raises(DatasetError, match="stores no behaviour preferences"):
        filter_preference_bands(dataset, [(0.1, 0.2)], source="stored")
    with pytest.raises(ValueError, match="objective must lie in"):
        filter_preference_bands(dataset, [(0.1, 0.2)], objective=2)
