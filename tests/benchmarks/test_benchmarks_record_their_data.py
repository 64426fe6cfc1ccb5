"""The evaluation-only benchmarks record their data's fingerprint and keep cells made on other data apart."""

from __future__ import annotations

import argparse
from pathlib import Path

import acting_range
import core
import diffusion_acting
import pytest


def test_diffusion_acting_refuses_to_extend_a_cell_of_other_data(embedded_dataset, tmp_path: Path) -> None:
    args = argparse.Namespace(out=tmp_path / "cells", cache=tmp_path / "models", dataset="data.h5", threads=1)
    store = core.CellStore(args.out)
    store.save("seed0", {"seed": 0, "data_fingerprint": "0" * 64, "fronts": {}})
    with pytest.raises(SystemExit, match="seed0.json was made on other data than data.h5"):
        diffusion_acting.run_seed(0, embedded_dataset, args)


def test_diffusion_acting_cells_record_their_data(embedded_dataset) -> None:
    args = argparse.Namespace(dataset="data.h5")
    cell = diffusion_acting.new_cell(0, args, embedded_dataset, 10)
    assert cell["data_fingerprint"] == embedded_dataset.fingerprint()


def test_acting_range_keeps_a_cell_of_other_data_and_names_it(embedded_dataset, tmp_path: Path, capsys) -> None:
    store = core.CellStore(tmp_path / "cells")
    stored = {"cell": "halfcheetah-amateur_mse_s0", "data_fingerprint": "0" * 64}
    store.save("halfcheetah-amateur_mse_s0", stored)
    args = argparse.Namespace(
        models=tmp_path / "no_models", bc_weights=None, adaptations=None, choose_acting_range=False
    )
    acting_range.run_cell("halfcheetah-amateur", embedded_dataset, "mse", 0, args, store)
    assert "halfcheetah-amateur_mse_s0: kept, but made on other data" in capsys.readouterr().out
    assert store.load("halfcheetah-amateur_mse_s0") == stored
