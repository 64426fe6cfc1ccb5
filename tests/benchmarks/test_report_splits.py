"""The learning-curve report's splits: the grid at the data's range of behaviour preferences, fronts against B, and
the cells by the precision of their machine."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
from curve_report import (
    behaviour_range,
    coverage_lines,
    in_behaviour_range,
    precision_line,
    report_methods,
    table_path,
    training_log_lines,
)


def test_inside_is_the_per_objective_box_of_the_behaviour_preferences_bounds_included() -> None:
    # behaviour preferences w_1 in [0.2, 0.6] (so w_2 in [0.4, 0.8])
    dataset = SimpleNamespace(estimated_preferences=lambda: np.array([[0.2, 0.8], [0.5, 0.5], [0.6, 0.4]]))
    grid = np.array([[0.0, 1.0], [0.19, 0.81], [0.2, 0.8], [0.4, 0.6], [0.6, 0.4], [0.61, 0.39], [1.0, 0.0]])
    inside = in_behaviour_range(behaviour_range(dataset))(grid)
    np.testing.assert_array_equal(inside, [False, False, True, True, True, False, False])


def _cell(seed: int, returns: list[list[float]]) -> dict:
    point = {"step": 10, "adapted": {"mean_returns": returns}}
    return {"dataset": "halfcheetah-amateur", "method": "mse", "seed": seed, "checkpoints": [point]}


def test_the_training_log_shows_each_value_at_the_first_row_and_the_checkpoints_over_seeds() -> None:
    def logged(seed: int, q_means: list[float]) -> dict:
        rows = [{"step": 1000 * (i + 1), "q_mean": q, "critic_loss": 1.0} for i, q in enumerate(q_means)]
        return {**_cell(seed, []), "checkpoints": [{"step": 2000}, {"step": 3000}], "train_log": rows}

    cells = [logged(0, [10.0, 20.0, 40.0]), logged(1, [30.0, 40.0, 80.0]), _cell(2, [])]  # seed 2 logged nothing
    lines = training_log_lines("halfcheetah-amateur", cells, report_methods(cells))
    assert lines[0] == "### Training log"
    assert lines[6:9] == [
        "| PRMORL MSE | 1000 | 2 | 20 ± 14 | 1 ± 0 | - | - |",
        "| PRMORL MSE | 2000 | 2 | 30 ± 14 | 1 ± 0 | - | - |",
        "| PRMORL MSE | 3000 | 2 | 60 ± 28 | 1 ± 0 | - | - |",
    ]
    assert training_log_lines("swimmer-amateur", cells, report_methods(cells)) == []


def test_front_against_b_gives_the_hypervolume_each_adds_to_the_other() -> None:
    # B = {(2000, 1000)}: Hv 2e6 from the origin. Seed 0's front {(1000, 2000)} has the same Hv and their union 3e6:
    # 1e6 beyond B, 1e6 of B uncovered. Seed 1's front holds B's point as well: 1e6 beyond, nothing uncovered.
    cells = [_cell(0, [[1000.0, 2000.0]]), _cell(1, [[1000.0, 2000.0], [2000.0, 1000.0]])]
    lines = coverage_lines("halfcheetah-amateur", cells, np.array([[2000.0, 1000.0]]), 2e6, np.zeros(2))
    assert lines[0] == "### Front against B (Hv in 1e6)"
    assert lines[4] == "| PRMORL MSE (adapted, step 10) | 1 ± 0 | 0.5 ± 0.71 |"


def test_cells_are_counted_by_the_precision_their_machine_trains_in() -> None:
    cells = [{"machine": {"bf16": True}}, {"machine": {"bf16": False}}, {"machine": {"bf16": False}}, {"machine": {}}]
    assert "bfloat16 1, float32 2, not recorded 1 " in precision_line(cells)


def test_a_report_of_other_cells_writes_its_table_beside_them() -> None:
    assert table_path(Path("benchmarks/results/d4morl"), None) == Path("benchmarks/results/d4morl/table.md")
    assert table_path(Path("benchmarks/results/mosb"), None) == Path("benchmarks/results/mosb/table.md")
    assert table_path(Path("benchmarks/results/mosb"), Path("t.md")) == Path("t.md")


def test_a_method_the_registry_lacks_is_labelled_from_its_cell() -> None:
    # A cell written by a newer checkout, whose registry added "mse-eta7": its base method, the cell's own label.
    newer = {**_cell(0, [[1000.0, 2000.0]]), "method": "mse-eta7", "label": "PRMORL MSE, eta 7",
             "model_kwargs": {"bc_scale": 7.0}}  # fmt: skip
    methods = report_methods([newer, _cell(1, [[1.0, 2.0]])])
    assert methods["mse-eta7"].label == "PRMORL MSE, eta 7"
    assert methods["mse-eta7"].is_prmorl and methods["mse-eta7"].base == "mse"
    assert methods["mse-eta7"].kwargs == {"bc_scale": 7.0}
    assert methods["mse"].label == "PRMORL MSE"
    lines = coverage_lines("halfcheetah-amateur", [newer], np.array([[2000.0, 1000.0]]), 2e6, np.zeros(2))
    assert lines[4].startswith("| PRMORL MSE, eta 7 (adapted, step 10) |")
