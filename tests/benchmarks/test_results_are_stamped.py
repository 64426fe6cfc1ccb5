"""Every JSON result under ``benchmarks/results`` carries the provenance stamp: the commit it comes from, measured
(``core.provenance``) or, for results stored before they carried one, read from git and marked so."""

from __future__ import annotations

import json
import re

import pytest
from core import RESULTS, provenance, retroactive_provenance, stamped_commits

COMMIT = re.compile(r"[0-9a-f]{40}")


def test_every_stored_result_names_its_commit() -> None:
    paths = sorted(RESULTS.rglob("*.json"))
    assert len(paths) > 400  # the folder is there, not an empty glob
    unstamped = [
        str(path.relative_to(RESULTS))
        for path in paths
        if not (commits := stamped_commits(json.loads(path.read_text(encoding="utf-8"))))
        or not all(COMMIT.fullmatch(commit) for commit in commits)
    ]
    assert unstamped == []


def test_a_retroactive_stamp_says_where_its_commit_comes_from() -> None:
    stamped = [json.loads(path.read_text(encoding="utf-8")) for path in sorted(RESULTS.rglob("*.json"))]
    retroactive = [record for record in stamped if record.get("code", {}).get("stamped_from") == "git log"]
    assert retroactive, "the results stored before stamps keep the mark that their commit came from git"
    stamp = retroactive_provenance(RESULTS / "speed" / "speed.json")
    assert stamp["code"]["stamped_from"] == "git log" and COMMIT.fullmatch(stamp["code"]["commit"])


def test_a_new_result_and_a_file_of_runs_are_read_alike(tmp_path) -> None:
    record = provenance()
    assert stamped_commits(record) == [record["code"]["commit"]]
    assert stamped_commits({"runs": [record, record]}) == [record["code"]["commit"]] * 2
    assert stamped_commits({"runs": [record, {"seed": 1}]}) == []  # one unstamped run leaves the file unstamped
    assert stamped_commits([record]) == []
    with pytest.raises(ValueError, match="no commit stored it"):
        (tmp_path / "new.json").write_text("{}")
        retroactive_provenance(tmp_path / "new.json")
