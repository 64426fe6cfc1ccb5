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

#: The stored models evaluated again (``acting_range.py``), each folder with its own cells.
ACTING_RANGE_EXPERIMENTS = (
    "acting_range", "acting_range_chosen", "acting_range_full", "adaptation_settings", "bc_weight_sweep",
    "bc_weight_sweep_diffusion", "bc_weight_sweep_diffusion_1candidate", "diffusion_gap/candidates1",
    "diffusion_gap/candidates5", "diffusion_gap/candidates50", "flow_imitation_end",
)  # fmt: skip


def rebuild(script: str, experiment: str, tmp_path, *options: str):
    """The folder of ``experiment`` rebuilt in ``tmp_path`` (its name kept: a report names its folder) by
    ``script --report``; an empty data cache, where the script takes one, shows that no data are read."""
    out = tmp_path / experiment
    shutil.copytree(RESULTS / experiment, out, ignore=shutil.ignore_patterns("*.md", "plots"))
    command = [sys.executable, str(RESULTS.parent / script), "--report", "--out", str(out), *options]
    subprocess.run(command, check=True, capture_output=True, timeout=600)
    return out


@pytest.mark.parametrize("experiment", sorted(REPORTS))
def test_a_measurement_report_is_rebuilt_from_its_files(experiment: str) -> None:
    assert report_text(experiment) == (RESULTS / experiment / "report.md").read_text(encoding="utf-8")


@pytest.mark.slow
@pytest.mark.parametrize("experiment", CURVE_EXPERIMENTS)
def test_a_learning_curve_report_is_rebuilt_from_its_cells(experiment: str, tmp_path) -> None:
    out = rebuild("learning_curves.py", experiment, tmp_path, "--cache-data", str(tmp_path / "no-data"))
    for name in ("report.md", "table.md"):
        assert (out / name).read_text(encoding="utf-8") == (RESULTS / experiment / name).read_text(encoding="utf-8")


@pytest.mark.slow
@pytest.mark.parametrize("experiment", ACTING_RANGE_EXPERIMENTS)
def test_a_re_evaluation_report_is_rebuilt_from_its_cells(experiment: str, tmp_path) -> None:
    out = rebuild("acting_range.py", experiment, tmp_path, "--cache-data", str(tmp_path / "no-data"))
    assert (out / "report.md").read_text(encoding="utf-8") == (RESULTS / experiment / "report.md").read_text("utf-8")


def test_the_critic_sensitivity_report_is_rebuilt_from_its_runs(tmp_path) -> None:
    out = rebuild("critic_action_sensitivity.py", "critic_action_sensitivity", tmp_path)
    expected = (RESULTS / "critic_action_sensitivity" / "report.md").read_text(encoding="utf-8")
    assert (out / "report.md").read_text(encoding="utf-8") == expected


def test_the_preference_sweep_report_is_rebuilt_from_its_cells(tmp_path) -> None:
    out = rebuild("preference_sweep.py", "preference_sweep", tmp_path)
    expected = (RESULTS / "preference_sweep" / "report.md").read_text(encoding="utf-8")
    assert (out / "report.md").read_text(encoding="utf-8") == expected


def test_the_own_preference_report_is_rebuilt_from_its_cells(tmp_path) -> None:
    out = rebuild("own_preference.py", "own_preference", tmp_path)
    expected = (RESULTS / "own_preference" / "report.md").read_text(encoding="utf-8")
    assert (out / "report.md").read_text(encoding="utf-8") == expected


def test_the_mosb_summary_is_rebuilt_from_the_mosb_cells(tmp_path) -> None:
    command = [sys.executable, str(RESULTS.parent / "mosb_summary.py"), "--out", str(tmp_path)]
    subprocess.run(command, check=True, capture_output=True, timeout=600)
    expected = (RESULTS / "mosb_summary" / "report.md").read_text(encoding="utf-8")
    assert (tmp_path / "report.md").read_text(encoding="utf-8") == expected
