"""The Diffusion acting study's comparison: float32 fronts of several folders, paired by seed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from core import CellStore
from diffusion_acting import compare_report

from sb3_prmorl import embedded_dataset_path, load_dataset
from sb3_prmorl.cli import behaviour_row


def _store(folder: Path, candidates: int, fronts: dict[int, tuple[float, float, float]]) -> None:
    store = CellStore(folder)
    for seed, (hv, eu, seconds) in fronts.items():
        front = {"candidates": candidates, "episodes": 5, "hypervolume": hv, "expected_utility": eu, "seconds": seconds}
        cell = {"seed": seed, "dataset": str(embedded_dataset_path()), "steps": 10, "code": {"commit": "abcdef0123"}}
        store.save(f"seed{seed}", {**cell, "fronts": {"fp32": front}})


def test_differences_are_paired_by_the_seeds_every_folder_has(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    b = behaviour_row(load_dataset(embedded_dataset_path()), np.zeros(2))[1]
    _store(tmp_path / "many", 50, {0: (1.0 * b, 100.0, 300.0), 1: (0.9 * b, 110.0, 500.0), 2: (0.5 * b, 0.0, 1.0)})
    # Seed 2 is missing here, so it is left out of both rows.
    _store(tmp_path / "few", 5, {0: (0.9 * b, 104.0, 30.0), 1: (0.9 * b, 108.0, 50.0)})
    compare_report([tmp_path / "many", tmp_path / "few"])
    rows = capsys.readouterr().out.splitlines()
    assert "seeds [0, 1]" in rows[0]
    assert rows[4] == "| many | 50 | 0.95 ± 0.071 | 105 ± 7.1 | 0 ± 0 | 0 ± 0 | 400 | abcdef0 |"
    # Hv differences -0.1 B and 0 (mean -0.05 B, std 0.071 B); EU differences +4 and -2 (mean 1, std 4.2).
    assert rows[5] == "| few | 5 | 0.9 ± 0 | 106 ± 2.8 | -0.05 ± 0.071 | 1 ± 4.2 | 40 | abcdef0 |"


def test_folders_without_a_common_seed_are_refused(tmp_path: Path) -> None:
    _store(tmp_path / "a", 50, {0: (1.0, 1.0, 1.0)})
    _store(tmp_path / "b", 5, {1: (1.0, 1.0, 1.0)})
    with pytest.raises(SystemExit, match="no seed has a float32 front in every one of"):
        compare_report([tmp_path / "a", tmp_path / "b"])
