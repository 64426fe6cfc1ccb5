"""The critic-sensitivity report: per step, preference and w_bc, the seeds' mean +- std of lambda, of the critic's
zero-minus-corners value gap per objective, and of the actor's squared action and distance to the data's."""

from __future__ import annotations

import json
from pathlib import Path

from critic_action_sensitivity import report


def run(seed: int, lam: float, zero: list[float], corners: list[float], sq_norm: float, distance: float) -> dict:
    row = {
        "preference": [0.0, 1.0],
        "bc_weight": 0.2,
        "actor_sq_norm": sq_norm,
        "actor_sq_distance_to_data": distance,
        "q": {"data": [0.0, 0.0], "actor": [0.0, 0.0], "zero": zero, "corners": corners},
    }
    checkpoint = {"step": 5000, "train_seconds": 1.0, "lambda": lam, "rows": [row]}
    return {"dataset": "d", "method": "m", "seed": seed, "checkpoints": [checkpoint]}


def test_report_averages_the_seeds_and_subtracts_corner_values_from_zero_values(tmp_path: Path) -> None:
    (tmp_path / "d_m_s0.json").write_text(json.dumps(run(0, 0.01, [1.0, 5.0], [0.0, 2.0], 2.0, 0.5)))
    (tmp_path / "d_m_s1.json").write_text(json.dumps(run(1, 0.03, [3.0, 5.0], [2.0, 1.0], 3.0, 0.7)))
    lines = [line for line in report(tmp_path).splitlines() if line.startswith("| d | m |")]
    assert lines == [
        "| d | m | 5000 | [0.0, 1.0] | 0.2 | 2 | 0.02 ± 0.014 | [1 ± 0, 3.5 ± 0.71] | 2.5 ± 0.71 | 0.6 ± 0.14 |"
    ]
