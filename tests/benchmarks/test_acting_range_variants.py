"""acting_range.py evaluates a stored model in each variant on the same episodes, at the w_bc each one names."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
if str(BENCHMARKS) not in sys.path:
    sys.path.insert(0, str(BENCHMARKS))

import acting_range  # noqa: E402
import core  # noqa: E402

from sb3_prmorl import PRMORL  # noqa: E402
from sb3_prmorl.toy import small_policy_kwargs  # noqa: E402

NAME = "halfcheetah-amateur_mse_s0"


def _args(tmp_path: Path, bc_weights: list[float] | None) -> argparse.Namespace:
    return argparse.Namespace(
        models=tmp_path / "models", bc_weights=bc_weights, preferences=3, episodes=1, diffusion_candidates=4
    )


def test_fixed_bc_weights_beside_the_model_as_trained(embedded_dataset, tmp_path: Path) -> None:
    model = PRMORL("MSEPolicy", dataset=embedded_dataset, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    model.learn(20)
    (tmp_path / "models").mkdir()
    model.save(tmp_path / "models" / f"{NAME}.zip")
    store = core.CellStore(tmp_path / "cells")
    acting_range.run_cell("halfcheetah-amateur", embedded_dataset, "mse", 0, _args(tmp_path, [0.5, 1.0]), store)
    cell = store.load(NAME)
    assert cell["variants"] == ["as_trained", "w_bc_0.5", "w_bc_1"]
    # Not adapted, the model acts at its default w_bc 0.5: the same weights and, on the same episodes, the same front.
    assert cell["as_trained"]["bc_weights"] == cell["w_bc_0.5"]["bc_weights"] == [0.5] * 3
    assert cell["as_trained"]["mean_returns"] == cell["w_bc_0.5"]["mean_returns"]
    assert cell["w_bc_1"]["bc_weights"] == [1.0] * 3
    assert cell["w_bc_1"]["mean_returns"] != cell["w_bc_0.5"]["mean_returns"]

    acting_range.report(argparse.Namespace(out=tmp_path))
    table = (tmp_path / "acting_range.md").read_text()
    assert "| Hv, as trained | Hv, w bc 0.5 | Hv, w bc 1 | EU, as trained |" in table


def test_a_cell_of_other_variants_is_kept_and_named(embedded_dataset, tmp_path: Path, capsys) -> None:
    store = core.CellStore(tmp_path / "cells")
    stored = {"cell": NAME, "data_fingerprint": embedded_dataset.fingerprint()}  # the two acting ranges
    store.save(NAME, stored)
    acting_range.run_cell("halfcheetah-amateur", embedded_dataset, "mse", 0, _args(tmp_path, [1.0]), store)
    assert "made with other variants ['as_trained', 'within_data']" in capsys.readouterr().out
    assert store.load(NAME) == stored
