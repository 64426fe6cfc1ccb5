"""The committed reports, which the documentation's benchmark pages include, are what the report code makes of the
committed results: rebuilt from the stored files they come out byte for byte the same."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest
from core import RESULTS
from measurement_report import REPORTS, report_text

#: The learning-curve experiments whose data summaries are stored beside their cells, so that their report is
#: rebuilt without the data (the others' reports need data that the repository cannot make again bit for bit).
CURVE_EXPERIMENTS = ("d4morl", "mosb_d4rl_return", "mosb_policy_files")


@pytest.mark.parametrize("experiment", sorted(REPORTS))
def test_a_measurement_report_is_rebuilt_from_its_files(experiment: str) -> None:
    assert report_text(experiment) == (RESULTS / experiment / "report.md").read_text(encoding="utf-8")


@pytest.mark.slow
@pytest.mark.parametrize("experiment", CURVE_EXPERIMENTS)
def test_a_learning_curve_report_is_rebuilt_from_its_cells(experiment: str, tmp_path) -> None:
    # The report names its folder, so the copy keeps the name; an empty data cache proves no data are read.
    out = tmp_path / experiment
    for part in ("cells", "data"):
        shutil.copytree(RESULTS / experiment / part, out / part)
    command = [sys.executable, str(RESULTS.parent / "learning_curves.py"), "--report", "--out", str(out)]
    subprocess.run([*command, "--cache-data", str(tmp_path / "no-data")], check=True, capture_output=True, timeout=600)
    for name in ("report.md", "table.md"):
        assert (out / name).read_text(encoding="utf-8") == (RESULTS / experiment / name).read_text(encoding="utf-8")
