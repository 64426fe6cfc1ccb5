"""The command line: info, train --evaluate, evaluate, adapt and plot run end to end; bad input is one clear line."""

import importlib.util
import json
import sys

import numpy as np
import pytest

from sb3_prmorl import PRMORL
from sb3_prmorl.cli import CommandError, main
from sb3_prmorl.evaluation import ParetoFrontResult

FAST = ["--max-steps", "15", "--divisions", "3", "--episodes", "1"]
HAS_MATPLOTLIB = importlib.util.find_spec("matplotlib") is not None


def test_train_evaluate_adapt_plot(dataset_file, tmp_path, capsys):
    run = tmp_path / "run"
    args = ["--no-progress", "train", "--dataset", dataset_file, "--steps", "10", "--batch-size", "16"]
    assert main([*args, "--evaluate", *FAST, "--output", str(run)]) == 0
    out = capsys.readouterr().out
    assert "adapted w_bc" in out and "behaviour data (B)" in out and "Hv" in out
    assert (run / "model.zip").exists() and (run / "front.json").exists()
    assert (run / "front.png").exists() == HAS_MATPLOTLIB and ("no plot:" in out) != HAS_MATPLOTLIB
    assert len(json.loads((run / "front.json").read_text())["preferences"]) == 4

    assert (
        main(["--no-progress", "evaluate", str(run / "model.zip"), "--adapt", "none", "--bc-weight", "0.7", *FAST]) == 0
    )
    assert "w_bc=0.7" in capsys.readouterr().out
    adapted = tmp_path / "adapted.zip"
    adapt = ["adapt", str(run / "model.zip"), "--iterations", "1", "--trajectories", "2", "--divisions", "2"]
    assert main(["--no-progress", *adapt, "--max-steps", "15", "--output", str(adapted)]) == 0
    # The file holds the weights just adapted at the 3 preferences, beside train --evaluate's 2 others.
    printed = capsys.readouterr().out.splitlines()[-1]
    table = PRMORL.load(adapted).bc_weights
    new = np.all(np.isclose(table.preferences[:, None], [[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]]), axis=2).any(axis=1)
    assert len(table.weights) == 5 and new.sum() == 3, table.preferences
    weights = table.weights[new]
    assert f"min {weights.min():.3f}, mean {weights.mean():.3f}, max {weights.max():.3f}" in printed, printed
    assert PRMORL.load(run / "model.zip").bc_weights.weights.shape == (4,)
    if HAS_MATPLOTLIB:
        plot = ["plot", str(run / "front.json"), "--dataset", dataset_file, "--output", str(tmp_path / "p.png")]
        assert main(plot) == 0
        assert (tmp_path / "p.png").stat().st_size > 0


def test_train_evaluate_chooses_the_acting_range(dataset_file, tmp_path, capsys):
    run = tmp_path / "run"
    args = ["--no-progress", "train", "--dataset", dataset_file, "--steps", "10", "--batch-size", "16", "--evaluate"]
    assert main([*args, *FAST, "--choose-acting-range", "--output", str(run)]) == 0
    line = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("acting range:"))
    # The saved model acts in the mode the line names, and that mode had the higher utility.
    within = PRMORL.load(run / "model.zip").act_within_data_preferences
    assert ("within the data's preferences" in line) is within, line
    given, inside = (float(part.split()[-1]) for part in line.split("range: ")[-1].split(",")[:2])
    assert within is (inside > given), line

    # A model that does not know its data's range gets one line and exit code 2.
    model = PRMORL.load(run / "model.zip")
    model.data_preference_range = None
    model.save(tmp_path / "no_range.zip")
    assert main(["evaluate", str(tmp_path / "no_range.zip"), *FAST, "--adapt", "none", "--choose-acting-range"]) == 2
    assert "--choose-acting-range: the model has no data_preference_range" in capsys.readouterr().err


def test_plot_without_matplotlib_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib fails
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    result = ParetoFrontResult.from_returns(np.eye(2), np.ones((2, 1, 2)), np.full(2, 0.5))
    result.to_json(tmp_path / "front.json")
    assert main(["plot", str(tmp_path / "front.json"), "--output", str(tmp_path / "p.png")]) == 2
    error = capsys.readouterr().err.strip()
    assert error == "sb3-prmorl plot: error: plotting needs matplotlib: pip install sb3-prmorl[plot]"


def test_info(dataset_file, capsys):
    assert main(["info", dataset_file]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_trajectories"] == 6 and summary["behaviour_front_hypervolume"] > 0


def test_bad_inputs_are_reported(dataset_file, tmp_path, capsys):
    assert main(["info", str(tmp_path / "missing.h5")]) == 2
    assert "missing.h5" in capsys.readouterr().err
    (tmp_path / "bad.zip").write_text("nope")
    assert main(["evaluate", str(tmp_path / "bad.zip")]) == 2
    assert "not an sb3-prmorl model" in capsys.readouterr().err
    with pytest.raises(CommandError, match="not an sb3-prmorl model"):  # --debug shows the traceback instead
        main(["--debug", "evaluate", str(tmp_path / "bad.zip")])
    (tmp_path / "a_file").write_text("")
    assert main(["train", "--dataset", dataset_file, "--steps", "1", "--output", str(tmp_path / "a_file" / "run")]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("sb3-prmorl train: error: ") and "a_file" in error and "\n" not in error, error
    with pytest.raises(SystemExit):
        main(["train", "--policy", "transformer"])


@pytest.mark.parametrize(
    ("flag", "expected"),
    [
        ([], ("separate", None, 1)),
        (["--paper-settings"], ("augmented", 1_000_000, 2)),
        (["--paper-settings", "--policy-delay", "3"], ("augmented", 1_000_000, 3)),
    ],
)
def test_train_paper_settings(dataset_file, tmp_path, flag, expected):
    run = tmp_path / "run"
    args = ["--no-progress", "train", "--dataset", dataset_file, "--steps", "2", "--batch-size", "8", *flag]
    assert main([*args, "--output", str(run)]) == 0
    model = PRMORL.load(run / "model.zip")
    assert (model.preference_input, model.lr_decay_steps, model.policy_delay) == expected


@pytest.mark.parametrize(("flag", "expected"), [([], None), (["--fp32"], False), (["--bf16"], True)])
def test_train_precision_flags(dataset_file, tmp_path, flag, expected, capsys):
    run = tmp_path / "run"
    args = ["--no-progress", "train", "--dataset", dataset_file, "--steps", "2", "--batch-size", "8", *flag]
    assert main([*args, "--output", str(run)]) == 0
    model = PRMORL.load(run / "model.zip")
    assert model.use_bf16 is expected
    assert ("bfloat16" if model.bf16_enabled else "float32") in capsys.readouterr().out
