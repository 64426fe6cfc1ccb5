"""The Diffusion policy evaluates and adapts with the command line's candidate counts, and keeps its own."""

from sb3_prmorl import PRMORL, cli

FAST = ["--max-steps", "5", "--divisions", "1", "--episodes", "1"]


def test_candidate_counts_while_evaluating_and_adapting(dataset_file, tmp_path, capsys, monkeypatch):
    seen: list[tuple[str, int]] = []
    evaluate, adapt = cli.evaluate_pareto_front, PRMORL.adapt_weight

    def recording_evaluate(model, *args, **kwargs):
        seen.append(("evaluate", model.n_action_candidates))
        return evaluate(model, *args, **kwargs)

    def recording_adapt(model, *args, **kwargs):
        seen.append(("adapt", model.n_action_candidates))
        return adapt(model, *args, **kwargs)

    monkeypatch.setattr(cli, "evaluate_pareto_front", recording_evaluate)
    monkeypatch.setattr(PRMORL, "adapt_weight", recording_adapt)
    run = tmp_path / "run"
    args = [
        "--no-progress",
        "train",
        "--policy",
        "diffusion",
        "--dataset",
        dataset_file,
        "--steps",
        "2",
        "--baseline",
        "none",
    ]
    counts = ["--diffusion-candidates", "3", "--diffusion-adapt-candidates", "2"]
    assert cli.main([*args, "--batch-size", "8", "--evaluate", *FAST, *counts, "--output", str(run)]) == 0
    assert seen == [("evaluate", 3), ("adapt", 2), ("evaluate", 3)]
    note = [line for line in capsys.readouterr().out.splitlines() if line.startswith("diffusion:")]
    assert note == [
        "diffusion: candidate actions per state 3 to evaluate (--diffusion-candidates), 2 to adapt w_bc "
        "(--diffusion-adapt-candidates); the model's own 50 would take about 8.4x and 10.0x the time"
    ]
    assert PRMORL.load(run / "model.zip").n_action_candidates == 50

    seen.clear()
    assert cli.main(["--no-progress", "adapt", str(run / "model.zip"), "--iterations", "1", "--trajectories", "2",
                     "--divisions", "1", "--max-steps", "5", "--diffusion-candidates", "4"]) == 0  # fmt: skip
    assert seen == [("adapt", 4)]
    assert PRMORL.load(run / "model.zip").n_action_candidates == 50
