"""The benchmark core: its cell store, its registries' settings per data, its provenance and its timer."""

from __future__ import annotations

from pathlib import Path

import core
import pytest

from sb3_prmorl import PAPER_SETTINGS
from sb3_prmorl.precision import bf16_is_fast


def test_cell_store_round_trips_and_never_replaces_on_create(tmp_path):
    store = core.CellStore(tmp_path / "cells")
    assert store.load("a") is None
    store.save("a", {"step": 1})
    store.save("a", {"step": 2})
    assert store.load("a") == {"step": 2}
    assert store.create("b", {"first": True})
    assert not store.create("b", {"first": False})
    assert store.load("b") == {"first": True}
    assert store.cells() == [{"step": 2}, {"first": True}]
    assert not list((tmp_path / "cells").glob("*.tmp*"))


def test_mosb_data_train_prmorl_at_every_preference_with_the_papers_eta():
    data = core.DATASETS["mosb-halfcheetah-medium"]
    assert data.env_id == "MOSB-HalfCheetah-v5" and data.hv_unit == 1e7 and data.paper_hv["B"] == 1.32
    assert data.model_kwargs(core.METHODS["mse"]) == {"theta": 1.0, "bc_scale": 0.01}
    assert data.model_kwargs(core.METHODS["mse-delay2"]) == {"theta": 1.0, "bc_scale": 0.01, "policy_delay": 2}
    assert data.model_kwargs(core.METHODS["bcp"]) == {}


def test_d4morl_data_use_the_library_defaults_or_the_papers_settings():
    gapped = core.DATASETS["halfcheetah-amateur-gapped"]
    assert (gapped.base, gapped.gap_variant, gapped.paper_hv["B"]) == ("halfcheetah-amateur", "gapped", 5.68)
    assert gapped.model_kwargs(core.METHODS["mse"]) == {}
    paper = gapped.model_kwargs(core.METHODS["diffusion-paper"])
    assert paper == {**PAPER_SETTINGS, "theta": 1.0, "bc_scale": 100.0}
    assert core.DATASETS["swimmer-expert"].model_kwargs(core.METHODS["cvae-paper"])["theta"] == 0.0


def test_a_missing_mosb_file_names_the_command_that_makes_it(tmp_path):
    with pytest.raises(SystemExit, match="make_mosb_datasets.py --env MOSB-Walker2d-v5 --kinds medium-replay"):
        core.DATASETS["mosb-walker2d-medium-replay"].load(tmp_path)
    # The Hopper sets are read from the three-objective Hopper's run (medium files come from committed policies).
    with pytest.raises(SystemExit, match="make_mosb_datasets.py --env MO-Hopper-3obj-v5 --kinds medium-replay "):
        core.DATASETS["mosb-hopper-medium-replay"].load(tmp_path)


def test_provenance_and_timer():
    stamp = core.provenance()
    assert set(stamp) == {"command", "code", "machine", "load_average", "started_utc"}
    assert {"commit", "library_changes"} <= set(stamp["code"]) and stamp["started_utc"].endswith("Z")
    # The precision the default use_bf16=None trains in on this machine, which changes one seed's result.
    assert stamp["machine"]["bf16"] is bf16_is_fast("cpu") and stamp["machine"]["cpu_model"]
    timer = core.Timer()
    for _ in range(2):
        with timer:
            sum(range(1000))
    assert timer.seconds > 0


def test_code_version_is_that_of_the_library_run_not_of_the_working_directory(tmp_path, monkeypatch):
    import subprocess

    import sb3_prmorl

    checkout = Path(sb3_prmorl.__file__).resolve().parents[1]
    if not (checkout / ".git").exists():
        pytest.skip("the library is not run from a git checkout")
    expected = subprocess.run(["git", "-C", str(checkout), "rev-parse", "HEAD"], capture_output=True, text=True)
    monkeypatch.chdir(tmp_path)  # a benchmark run from elsewhere (a worktree on PYTHONPATH) records its own code
    assert core.code_version()["commit"] == expected.stdout.strip() != ""


def test_three_objective_data_have_a_reference_point_below_the_energy_objective():
    data = core.DATASETS["hopper-3obj-medium-replay"]
    assert data.env_id == "MO-Hopper-3obj-v5" and data.is_mosb
    assert data.reference(3).tolist() == [-100.0, -100.0, -100.0]
    assert core.DATASETS["halfcheetah-amateur"].reference(2).tolist() == [0.0, 0.0]
    assert core.model_kwargs("mse", data, 5) == {"theta": 1.0, "bc_scale": 0.1}


def test_a_cell_is_made_on_other_data_only_when_it_records_another_fingerprint():
    assert core.made_on_other_data({"data_fingerprint": "a"}, "b")
    assert not core.made_on_other_data({"data_fingerprint": "a"}, "a")
    assert not core.made_on_other_data({}, "a")  # older than the fingerprints: taken as these data
    assert not core.made_on_other_data(None, "a")
    assert core.made_on_other_data({"data_fingerprint": "a"}, None)


def test_the_flow_regulariser_is_registered_beside_the_others():
    flow, defaults = core.METHODS["flow"], core.METHODS["flow-defaults"]
    assert (flow.policy, flow.base) == (defaults.policy, defaults.base) == ("FlowPolicy", "flow")
    assert defaults.library_defaults and not flow.library_defaults
    assert core.DATASETS["mosb-halfcheetah-medium"].model_kwargs(defaults) == {}
