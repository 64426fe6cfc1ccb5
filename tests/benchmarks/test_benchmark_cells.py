"""Benchmark cells: trained through their checkpoints once, resumed where they stopped, stored whole on Ray."""

from __future__ import annotations

import dataclasses
import os
import secrets
import sys
from pathlib import Path

import core
import curve_report
import learning_curves as lc
import numpy as np
import pytest

TINY = lc.Protocol(checkpoints=(2, 4), episodes=1, preferences=3, intermediate_adapt_preferences=2, max_steps=3)


def _task(method: str, protocol: lc.Protocol = TINY, **kwargs) -> lc.CellTask:
    data = core.DATASETS["halfcheetah-amateur"]
    return lc.CellTask(
        name=f"toy_{method}",
        dataset="toy",
        method=method,
        seed=0,
        env_id="MO-HalfCheetah-v2",
        model_kwargs={**core.model_kwargs(method, data, diffusion_candidates=2), "batch_size": 16, **kwargs},
        protocol=protocol,
    )


def test_a_cell_runs_its_checkpoints_and_resumes_where_it_stopped(embedded_dataset, tmp_path: Path) -> None:
    store = core.CellStore(tmp_path / "cells")
    first = _task("mse", dataclasses.replace(TINY, checkpoints=(2,)))
    cell = lc.run_resumable(first, embedded_dataset, store, tmp_path)
    assert [point["step"] for point in cell["checkpoints"]] == [2]
    assert set(cell["checkpoints"][0]) >= {"fixed", "adapted", "protocol"}
    assert cell["checkpoints"][0]["protocol"]["max_steps"] == 3 and cell["code"]["commit"]
    assert store.load(first.name) == cell and (tmp_path / f"{first.name}.zip").is_file()
    # The settings the library chose from the data are recorded (this D4MORL set: theta 0 and the D4MORL eta).
    assert cell["settings_from_data"]["kind"] == "multi-preference" and cell["settings_from_data"]["theta"] == 0.0

    longer = _task("mse")  # the same cell with a later checkpoint goes on from the stored model
    cell = lc.run_resumable(longer, embedded_dataset, store, tmp_path)
    assert [point["step"] for point in cell["checkpoints"]] == [2, 4]
    assert cell["resumed_at"] == [2] and longer.is_complete(store.load(longer.name))
    before = store.path(longer.name).read_text()
    lc.run_resumable(longer, embedded_dataset, store, tmp_path)  # nothing left to train
    assert store.path(longer.name).read_text() == before


def test_a_fixed_only_cell_gains_its_last_adapted_front_without_retraining(
    embedded_dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    store = core.CellStore(tmp_path / "cells")
    fixed_only = _task("diffusion", dataclasses.replace(TINY, adapt=False, diffusion_final_candidates=3))
    cell = lc.run_resumable(fixed_only, embedded_dataset, store, tmp_path)
    assert fixed_only.is_complete(cell) and all("adapted" not in point for point in cell["checkpoints"])
    fixed_front = cell["checkpoints"][-1]["fixed"]

    sampled = []  # the candidates the policy samples at each adaptation rollout
    adapt = lc.PRMORL.adapt_weight
    adapting = dataclasses.replace(fixed_only, protocol=dataclasses.replace(fixed_only.protocol, adapt=True,
                                                                           diffusion_adapt_candidates=1))  # fmt: skip
    assert not adapting.is_complete(cell)
    with monkeypatch.context() as patch:
        patch.setattr(
            lc.PRMORL,
            "adapt_weight",
            lambda model, *a, **k: sampled.append(model.n_action_candidates) or adapt(model, *a, **k),
        )
        patch.setattr(lc.PRMORL, "learn", lambda *a, **k: pytest.fail("a stored checkpoint is never retrained"))
        cell = lc.run_resumable(adapting, embedded_dataset, store, tmp_path)
    first, last = cell["checkpoints"]
    assert "adapted" not in first and set(last) >= {"fixed", "adapted", "adapted_code"}
    assert last["fixed"] == fixed_front  # the fixed front as it was
    assert sampled == [1] and last["protocol"]["adapt_action_candidates"] == 1
    assert last["protocol"]["n_action_candidates"] == 3 and last["protocol"]["adapt_preferences"] == 3
    assert adapting.is_complete(store.load(adapting.name)) and curve_report.main_variant(cell) == "adapted"

    other = dataclasses.replace(_task("mse", dataclasses.replace(TINY, adapt=False)), name="toy_other")
    lc.run_resumable(other, embedded_dataset, store, tmp_path)
    more_episodes = dataclasses.replace(other, protocol=dataclasses.replace(TINY, episodes=2))
    with pytest.raises(SystemExit, match="another protocol .*n_episodes"):
        lc.run_resumable(more_episodes, embedded_dataset, store, tmp_path)


def test_a_cell_whose_model_is_gone_is_refused(embedded_dataset, tmp_path: Path) -> None:
    store = core.CellStore(tmp_path / "cells")
    task = _task("bcp", dataclasses.replace(TINY, checkpoints=(2,)))
    lc.run_resumable(task, embedded_dataset, store, tmp_path)
    (tmp_path / f"{task.name}.zip").unlink()
    with pytest.raises(SystemExit, match="model .* is gone"):
        lc.run_resumable(_task("bcp"), embedded_dataset, store, tmp_path)


def test_ray_path_names_the_extra(embedded_dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails
    with pytest.raises(SystemExit, match=r"sb3-prmorl\[ray\]"):
        lc.run_on_cluster([_task("bcp")], {"toy": embedded_dataset}, core.CellStore(tmp_path), "auto")


def test_a_complete_cell_is_kept_and_an_incomplete_one_replaced(
    embedded_dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    store = core.CellStore(tmp_path / "cells")
    complete, partial = _task("bcp"), dataclasses.replace(_task("bcp"), name="toy_partial")
    store.save(complete.name, {"checkpoints": [{"step": 2}, {"step": 4}], "mark": "first"})
    store.save(partial.name, {"checkpoints": [{"step": 2}], "mark": "cut off"})

    def fake_run_cells(tasks, datasets, runner, on_result, address, modules):  # results as Ray would return them
        for task in tasks:
            on_result(task, {"checkpoints": [{"step": 2}, {"step": 4}], "mark": "second"})

    monkeypatch.setattr(lc, "run_cells", fake_run_cells)
    lc.run_on_cluster([complete, partial], {"toy": embedded_dataset}, store, "auto")
    assert store.load(complete.name)["mark"] == "first"
    assert store.load(partial.name)["mark"] == "second"


def test_ray_runs_a_raising_cell_once(embedded_dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("ray")
    token = tmp_path / "ray_token"
    token.write_text(secrets.token_hex(32))
    monkeypatch.setenv("RAY_AUTH_TOKEN_PATH", str(token))  # the Ray started here needs one, kept out of ~/.ray
    good = _task("bcp", dataclasses.replace(TINY, checkpoints=(2,)))
    bad = _task("bcp", good.protocol, no_such_argument=1)
    bad = dataclasses.replace(bad, name="toy_bad")
    store = core.CellStore(tmp_path / "ray")
    with pytest.raises(SystemExit, match="1 cell.* failed: toy_bad"):
        lc.run_on_cluster([good, bad], {"toy": embedded_dataset}, store, "local")
    assert store.load(bad.name) is None
    cluster = store.load(good.name)
    assert cluster["machine"]["torch_threads"] == 1 and cluster["machine"]["pid"] != os.getpid()

    serial = lc.train_cell(good, embedded_dataset)
    assert _fronts(cluster) == _fronts(serial)  # the same seeded cell, on a Ray worker or here


def _fronts(cell: dict) -> list[dict]:
    """A cell's fronts less their timings."""
    return [{k: v for k, v in point["front"].items() if k != "seconds"} for point in cell["checkpoints"]]


def test_a_cell_evaluates_against_the_data_reference_point(embedded_dataset) -> None:
    protocol = dataclasses.replace(TINY, checkpoints=(2,))
    at_origin = lc.train_cell(_task("bcp", protocol), embedded_dataset)
    below = lc.train_cell(dataclasses.replace(_task("bcp", protocol), ref_point=(-100.0, -100.0)), embedded_dataset)
    first, second = at_origin["checkpoints"][0], below["checkpoints"][0]
    assert second["protocol"]["ref_point"] == [-100.0, -100.0] and "ref_point" not in first["protocol"]
    assert first["front"]["mean_returns"] == second["front"]["mean_returns"]  # the same seeded policy and episodes
    assert second["front"]["hypervolume"] > first["front"]["hypervolume"]


def test_a_cell_evaluates_on_the_grid_of_its_divisions(embedded_dataset) -> None:
    # 3 divisions, not 4: 5 evenly spaced points of the default 101 are the 4-division lattice itself.
    protocol = dataclasses.replace(TINY, checkpoints=(2,), preferences=None, divisions=3)
    point = lc.train_cell(_task("bcp", protocol), embedded_dataset)["checkpoints"][0]
    assert point["protocol"]["n_preferences"] == 4 and point["protocol"]["divisions"] == 3
    assert len(point["front"]["mean_returns"]) == 4
    # The report rebuilds that grid from the record (EUM of cells older than its record, EU splits, 3-D plots).
    np.testing.assert_allclose(curve_report.checkpoint_preferences(point, 2)[:, 0], [0.0, 1 / 3, 2 / 3, 1.0])
    front = {key: value for key, value in point["front"].items() if key != "expected_utility_max"}
    # Mean returns are stored to 3 decimals, so the rebuilt EUM is within 5e-4 of the recorded one.
    assert curve_report.front_eum(front, point) == pytest.approx(point["front"]["expected_utility_max"], abs=5e-4)


def test_a_cell_records_its_data_and_is_not_extended_on_other_data(embedded_dataset, tmp_path: Path) -> None:
    store = core.CellStore(tmp_path / "cells")
    short = dataclasses.replace(
        _task("bcp", dataclasses.replace(TINY, checkpoints=(2,))), data_fingerprint=embedded_dataset.fingerprint()
    )
    cell = lc.run_resumable(short, embedded_dataset, store, tmp_path)
    assert cell["data_fingerprint"] == embedded_dataset.fingerprint()
    stored = {short.name: store.load(short.name)}
    assert lc.cells_on_other_data([short], stored, store) == []

    regenerated = dataclasses.replace(short, data_fingerprint="0" * 64)
    # Complete: kept and named; one more checkpoint would train on: refused, naming the file.
    assert lc.cells_on_other_data([regenerated], stored, store) == [short.name]
    longer = dataclasses.replace(regenerated, protocol=TINY)
    with pytest.raises(SystemExit, match=f"made on other data .*{short.name}.json"):
        lc.cells_on_other_data([longer], stored, store)


def test_a_cell_keeps_its_training_log_across_a_resume(embedded_dataset) -> None:
    models = []
    first = lc.train_cell(
        _task("mse", dataclasses.replace(TINY, checkpoints=(2,))),
        embedded_dataset,
        on_checkpoint=lambda cell, model: models.append(model),
        train_log_every=2,
    )
    assert [row["step"] for row in first["train_log"]] == [2]
    assert {"critic_loss", "q_mean", "actor_loss", "bc_loss", "lambda"} <= set(first["train_log"][0])
    # The resumed cell appends to the log it stored, with the mean of its own new window.
    longer = lc.train_cell(_task("mse"), embedded_dataset, resume=(first, models[-1]), train_log_every=2)
    assert [row["step"] for row in longer["train_log"]] == [2, 4]
    assert all(np.isfinite(value) for row in longer["train_log"] for value in row.values())
    assert longer["train_log"][0]["critic_loss"] != longer["train_log"][1]["critic_loss"]
