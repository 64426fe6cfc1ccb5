"""The paper-table benchmarks run each cell once: a finished cell is stored whole, once, and never recomputed."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import os
import secrets
import sys
from pathlib import Path

import pytest

from sb3_prmorl._io import write_text_exclusive
from sb3_prmorl.evaluation import ParetoFrontResult

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@pytest.fixture(scope="module")
def bench():
    """The ``benchmarks/d4morl_benchmark.py`` module (its siblings, such as ``core``, import as a script's do)."""
    if str(BENCHMARKS) not in sys.path:
        sys.path.insert(0, str(BENCHMARKS))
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
        model_kwargs=bench.d4morl_model_kwargs(method, "halfcheetah-amateur", diffusion_candidates=2),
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


def test_cells_run_once_and_build_the_table(embedded_dataset, bench, tmp_path: Path) -> None:
    dataset = embedded_dataset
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


def test_ray_path_names_the_extra(embedded_dataset, bench, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails
    with pytest.raises(SystemExit, match=r"sb3-prmorl\[ray\]"):
        bench.run_cells([_cell(bench, "bcp", adapt=False)], {"toy": embedded_dataset}, tmp_path,
                        lambda: None, ray_address="auto")  # fmt: skip


def test_exclusive_write_never_replaces(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "cell.json"
    assert write_text_exclusive(target, "first")
    assert not write_text_exclusive(target, "second")
    assert target.read_text() == "first"
    assert [path.name for path in target.parent.iterdir()] == ["cell.json"]  # no temporary file left


def test_a_complete_cell_is_never_rewritten(embedded_dataset, bench, tmp_path: Path) -> None:
    dataset = embedded_dataset
    spec = _cell(bench, "bcp", adapt=False)
    bench.run_cells([spec], {"toy": dataset}, tmp_path, lambda: None)
    path = spec.result_path(tmp_path, "front")
    before = (path.read_text(), path.stat().st_ino, path.stat().st_mtime_ns)
    results = {"front": json.loads(before[0])}
    results["front"]["hypervolume"] = -1.0  # a second run of the cell (a retried task, another sweep)
    assert not bench.store_cell(spec, results, tmp_path, dataset)
    assert (path.read_text(), path.stat().st_ino, path.stat().st_mtime_ns) == before


def test_an_incomplete_cell_is_run_again_whole(embedded_dataset, bench, tmp_path: Path) -> None:
    spec = _cell(bench, "mse", adapt=True)
    stale = spec.result_path(tmp_path, "fixed")
    stale.parent.mkdir(parents=True)
    stale.write_text("a store cut off before the adapted variant")
    assert not spec.is_done(tmp_path)
    bench.run_cells([spec], {"toy": embedded_dataset}, tmp_path, lambda: None)
    fixed = ParetoFrontResult.from_json(stale)
    adapted = ParetoFrontResult.from_json(spec.result_path(tmp_path, "adapted"))
    assert fixed.metadata["finished_utc"] == adapted.metadata["finished_utc"]  # both from the one new run


def test_ray_runs_a_raising_cell_once_and_sets_threads(
    embedded_dataset, bench, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ray = pytest.importorskip("ray")
    token = tmp_path / "ray_token"
    token.write_text(secrets.token_hex(32))
    monkeypatch.setenv("RAY_AUTH_TOKEN_PATH", str(token))  # the Ray started here needs one, kept out of ~/.ray
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the runner below travels to the worker
    attempts = tmp_path / "attempts.txt"

    def logged(spec, dataset):
        with open(attempts, "a") as log:
            log.write(spec.name + "\n")
        return bench.run_cell(spec, dataset)

    good = dataclasses.replace(_cell(bench, "bcp", adapt=False), torch_threads=1)
    bad = dataclasses.replace(good, name="toy_bad", model_kwargs={"no_such_argument": 1})
    dataset = embedded_dataset
    with pytest.raises(SystemExit, match="1 cell.* failed: toy_bad"):
        bench.run_cells([good, bad], {"toy": dataset}, tmp_path / "ray", lambda: None, "local", runner=logged)
    assert sorted(attempts.read_text().split()) == ["toy_bad", "toy_bcp"]  # the raising cell ran once
    assert not bad.is_done(tmp_path / "ray")
    front = ParetoFrontResult.from_json(good.result_path(tmp_path / "ray", "front"))
    assert front.metadata["machine"]["torch_threads"] == 1 and front.metadata["machine"]["pid"] != os.getpid()

    bench.run_cells([good], {"toy": dataset}, tmp_path / "serial", lambda: None)
    serial = ParetoFrontResult.from_json(good.result_path(tmp_path / "serial", "front"))
    assert front.to_dict() | {"metadata": None} == serial.to_dict() | {"metadata": None}
