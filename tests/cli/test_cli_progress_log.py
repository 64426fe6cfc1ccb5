"""A run shorter than --log-interval still gets its row in progress.csv (the logger dumps at the end of learn)."""

import csv

from sb3_prmorl.cli import main


def test_short_run_writes_progress_rows(dataset_file, tmp_path):
    run = tmp_path / "run"
    args = ["--no-progress", "train", "--dataset", dataset_file, "--steps", "3", "--batch-size", "8"]
    assert main([*args, "--log-interval", "1000", "--output", str(run)]) == 0
    with (run / "progress.csv").open() as file:
        rows = list(csv.DictReader(file))
    assert [row["time/gradient_steps"] for row in rows] == ["3"]
    assert main([*args, "--steps", "5", "--log-interval", "2", "--output", str(run)]) == 0
    with (run / "progress.csv").open() as file:
        assert [row["time/gradient_steps"] for row in csv.DictReader(file)] == ["2", "4", "5"]
