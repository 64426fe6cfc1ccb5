"""The main job: train --baseline bcp trains BC(P) at PRMORL's budget and sets the two fronts beside the data's;
--evaluate adapts w_bc on a coarser lattice than it evaluates."""

import json

import numpy as np
import pytest

from sb3_prmorl import PRMORL, load_dataset
from sb3_prmorl.baselines.bcp import BCP
from sb3_prmorl.cli import MAIN_JOB_DATASET, _adaptation_preferences, build_parser, main
from sb3_prmorl.metrics import hypervolume
from sb3_prmorl.preferences import evaluation_preferences
from tests.cli.test_cli_end_to_end import FAST, HAS_MATPLOTLIB


def test_the_baseline_is_trained_evaluated_and_reported_beside_prmorl(dataset_file, tmp_path, capsys):
    run = tmp_path / "run"
    args = ["--no-progress", "train", "--dataset", dataset_file, "--steps", "5", "--batch-size", "16", "--evaluate"]
    assert main([*args, *FAST, "--adapt", "none", "--output", str(run)]) == 0  # with BC(P), the default baseline
    out = capsys.readouterr().out
    assert "training the baseline BC(P) for the same 5 gradient steps" in out
    assert any(line.startswith("settings from the data: ") and "data (behaviour-preference spread" in line
               for line in out.splitlines())  # fmt: skip
    bcp = BCP.load(run / "bcp.zip")
    assert bcp.num_timesteps == 5
    front = json.loads((run / "front_bcp.json").read_text())
    table = {line.split()[0]: line.split() for line in out.splitlines() if line.startswith(("BC(P)", "behaviour"))}
    assert float(table["BC(P)"][1]) == pytest.approx(front["hypervolume"], rel=1e-3)
    # The line of ratios: each front's Hv over the data's, and PRMORL's over BC(P)'s, as computed from the files.
    prmorl = json.loads((run / "front.json").read_text())
    data_hv = float(table["behaviour"][3])
    line = next(line for line in out.splitlines() if line.startswith("Hv against the data's front B:"))
    assert f"BC(P) {front['hypervolume'] / data_hv:.2f} B" in line
    assert f"PRMORL's is {prmorl['hypervolume'] / front['hypervolume']:.2f}x BC(P)'s" in line
    assert hypervolume(np.asarray(front["mean_returns"]), np.zeros(2)) == pytest.approx(front["hypervolume"])
    assert (run / "front.png").exists() == HAS_MATPLOTLIB


def test_the_main_job_runs_on_single_preference_data_with_settings_chosen_from_them():
    args = build_parser().parse_args(["train"])
    assert args.dataset == MAIN_JOB_DATASET == "embedded:mosb-halfcheetah-medium"
    assert args.theta is None and args.bc_scale is None  # left to the data
    model = PRMORL("MSEPolicy", dataset=load_dataset(MAIN_JOB_DATASET), seed=0)
    assert model.settings_from_data["kind"] == "single-preference" and model.theta == 1.0


def test_evaluate_adapts_on_a_coarser_lattice_and_looks_the_rest_up(dataset_file, tmp_path, capsys):
    run = tmp_path / "run"
    args = ["--no-progress", "train", "--dataset", dataset_file, "--steps", "3", "--batch-size", "8", "--evaluate"]
    fast = ["--max-steps", "10", "--episodes", "1", "--divisions", "10", "--adapt-divisions", "2"]
    assert main([*args, *fast, "--output", str(run)]) == 0
    assert "adapted w_bc at 3 preferences (gradient)" in capsys.readouterr().out
    table = PRMORL.load(run / "model.zip").bc_weights
    np.testing.assert_allclose(table.preferences, [[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]])
    # By default: 21 preferences for two objectives, and never more than the evaluation has.
    assert len(_adaptation_preferences(2, None, evaluation_preferences(2))) == 21
    assert len(_adaptation_preferences(2, None, evaluation_preferences(2, 4))) == 5


def test_no_baseline_without_evaluate_or_with_none(dataset_file, tmp_path, capsys):
    args = ["--no-progress", "train", "--dataset", dataset_file, "--steps", "2", "--batch-size", "8"]
    assert main([*args, "--output", str(tmp_path / "a")]) == 0
    assert (
        main([*args, "--evaluate", *FAST, "--adapt", "none", "--baseline", "none", "--output", str(tmp_path / "b")])
        == 0
    )
    assert "training the baseline" not in capsys.readouterr().out
    assert not (tmp_path / "a" / "bcp.zip").exists() and not (tmp_path / "b" / "bcp.zip").exists()
    assert not (tmp_path / "b" / "front_bcp.json").exists()
