"""The learning-curve report keeps what it needs of each dataset beside the cells, and uses it where the data the
cells ran on are not here."""

from __future__ import annotations

import argparse

import curve_report
import numpy as np
import pytest
from curve_report import DataSummary, data_summaries

from sb3_prmorl.data import filter_preference_bands
from sb3_prmorl.toy import tradeoff_dataset


def _args(tmp_path):
    return argparse.Namespace(out=tmp_path, cache_data=tmp_path / "cache", pgmorl=None, n_trajectories=10)


def _serve(monkeypatch, datasets):
    def load(name, args):
        if name not in datasets:
            raise SystemExit(f"no data for {name}")
        return datasets[name]

    monkeypatch.setattr(curve_report, "load_named_dataset", load)


def test_summary_matches_the_data_and_is_used_once_they_are_gone(tmp_path, monkeypatch):
    data = filter_preference_bands(tradeoff_dataset(200, seed=1), [(0.4, 0.6)])
    cells = [{"dataset": "halfcheetah-amateur-gapped", "data_fingerprint": data.fingerprint()}]
    _serve(monkeypatch, {"halfcheetah-amateur-gapped": data})
    made = data_summaries(["halfcheetah-amateur-gapped"], cells, _args(tmp_path))["halfcheetah-amateur-gapped"]
    assert (tmp_path / "data" / "halfcheetah-amateur-gapped.json").is_file()
    np.testing.assert_array_equal(made.trajectory_returns, data.trajectory_returns())
    np.testing.assert_array_equal(made.behaviour_front, data.behaviour_front())
    assert made.preference_gaps == data.metadata["preference_gaps"] and made.n_objectives == 2
    estimated = data.estimated_preferences()
    assert made.behaviour_range == [estimated.min(axis=0).tolist(), estimated.max(axis=0).tolist()]

    _serve(monkeypatch, {})
    read = data_summaries(["halfcheetah-amateur-gapped"], cells, _args(tmp_path))["halfcheetah-amateur-gapped"]
    # Every float comes back exactly, so a report from the summary equals one from the data.
    assert read.behaviour_hv == made.behaviour_hv and read.fingerprint == made.fingerprint
    np.testing.assert_array_equal(read.trajectory_returns, made.trajectory_returns)


def test_a_stored_summary_of_the_cells_data_is_used_without_reading_the_data(tmp_path, monkeypatch):
    data = tradeoff_dataset(200, seed=1)
    cells = [{"dataset": "mosb-halfcheetah-medium", "data_fingerprint": data.fingerprint()}]
    _serve(monkeypatch, {"mosb-halfcheetah-medium": data})
    data_summaries(["mosb-halfcheetah-medium"], cells, _args(tmp_path))

    def refuse(name, args):
        raise AssertionError(f"{name} was read although its summary is stored")

    monkeypatch.setattr(curve_report, "load_named_dataset", refuse)
    used = data_summaries(["mosb-halfcheetah-medium"], cells, _args(tmp_path))["mosb-halfcheetah-medium"]
    assert used.fingerprint == data.fingerprint()


def test_other_data_here_give_way_to_the_cells_own_summary(tmp_path, monkeypatch):
    ran_on, other = tradeoff_dataset(200, seed=1), tradeoff_dataset(200, seed=2)
    cells = [{"dataset": "mosb-halfcheetah-medium", "data_fingerprint": ran_on.fingerprint()}]
    _serve(monkeypatch, {"mosb-halfcheetah-medium": ran_on})
    data_summaries(["mosb-halfcheetah-medium"], cells, _args(tmp_path))
    path = tmp_path / "data" / "mosb-halfcheetah-medium.json"
    written = path.read_text()
    _serve(monkeypatch, {"mosb-halfcheetah-medium": other})
    used = data_summaries(["mosb-halfcheetah-medium"], cells, _args(tmp_path))["mosb-halfcheetah-medium"]
    assert used.fingerprint == ran_on.fingerprint() and path.read_text() == written

    other_cells = [{"dataset": "mosb-halfcheetah-medium", "data_fingerprint": "f" * 64}]
    with pytest.raises(SystemExit, match=r"mosb-halfcheetah-medium: the data here .* not those its cells ran on"):
        data_summaries(["mosb-halfcheetah-medium"], other_cells, _args(tmp_path))


def test_no_data_and_no_summary_names_the_dataset(tmp_path, monkeypatch):
    _serve(monkeypatch, {})
    with pytest.raises(SystemExit, match=r"swimmer-amateur: no data here \(no data for swimmer-amateur\)"):
        data_summaries(["swimmer-amateur"], [{"dataset": "swimmer-amateur"}], _args(tmp_path))
    assert not (tmp_path / "data").exists()


def test_summary_round_trips(tmp_path):
    summary = DataSummary.of("swimmer-amateur", tradeoff_dataset(50, seed=3))
    summary.write(tmp_path / "s.json")
    read = DataSummary.read(tmp_path / "s.json")
    assert read.behaviour_range == summary.behaviour_range and read.behaviour_hv == summary.behaviour_hv
    np.testing.assert_array_equal(read.behaviour_front, summary.behaviour_front)
