"""The paper-table benchmarks run each cell once: a finished cell is stored and never recomputed."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from sb3_prmorl import load_dataset
from sb3_prmorl.evaluation import ParetoFrontResult

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.fixture(scope="module")
def bench():
    """The ``benchmarks/d4morl_benchmark.py`` module."""
    spec = importlib.util.spec_from_file_location("d4morl_benchmark", BENCHMARKS / "d4morl_benchmark.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["d4morl_benchmark"] = module
    spec.loader.exec_module(module)
    return module


def _cell(bench, method: str, adapt: bool):
    _, model_class, policy = bench.METHODS[method]
    return bench.CellSpec(
        name=f"toy_{method}",
        dataset="toy",
        method=method,
        model_class=model_class,
        policy=policy,
        model_kwargs=bench.d4morl_model_kwargs(method, "amateur", diffusion_candidates=2),
        env_id="MO-HalfCheetah-v2",
        steps=3,
        seed=0,
        n_episodes=1,
        adapt=adapt,
        adapt_iterations=1,
        adapt_trajectories=2,
        max_steps=3,
        metadata={"command": "pytest"},
    )


def test_cells_run_once_and_build_the_table(bench, tmp_path: Path) -> None:
    dataset = load_dataset("embedded")
    specs = [_cell(bench, "mse", adapt=True), _cell(bench, "bcp", adapt=False)]
    calls = []
    bench.run_cells(specs, {"toy": dataset}, tmp_path, lambda: calls.append(1))
    assert len(calls) == 2
    assert all(spec.is_done(tmp_path) for spec in specs)
    adapted = ParetoFrontResult.from_json(specs[0].result_path(tmp_path, "adapted"))
    assert adapted.metadata["command"] == "pytest" and adapted.metadata["variant"] == "adapted"
    assert "adaptation_seconds" in adapted.metadata["timings"]
    assert specs[1].variants == ("front",)

    bench.run_cells(specs, {"toy": dataset}, tmp_path, lambda: calls.append(1))
    assert len(calls) == 2  # nothing recomputed

    results = bench.load_results(tmp_path, specs)
    lines = bench.metric_tables(results, [("toy", "toy", dataset, 1e6)], ["bcp", "mse"], {"bcp": "BC(P)", "mse": "MSE"},
                                adapt_methods=["mse"])  # fmt: skip
    header = next(line for line in lines if line.startswith("| dataset"))
    assert header == "| dataset | B | BC(P) | MSE (w_bc fixed) | MSE (adapted) |"
    row = next(line for line in lines if line.startswith("| toy")).split("|")
    assert all(cell.strip() != "-" for cell in row[2:6])


def test_ray_path_names_the_extra(bench, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails
    with pytest.raises(SystemExit, match=r"sb3-prmorl\[ray\]"):
        bench.run_cells([_cell(bench, "bcp", adapt=False)], {"toy": load_dataset("embedded")}, tmp_path,
                        lambda: None, ray_address="auto")  # fmt: skip
