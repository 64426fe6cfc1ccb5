"""The data-chosen settings tell the benchmark tables' datasets apart: every MOSB set is single-preference data,
every D4MORL set (the gapped and narrow ones included) multi-preference data, from the committed data summaries; the
single-agent sets the check is known to misread are expected to fail."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sb3_prmorl.settings_from_data import data_kind

RESULTS = Path(__file__).resolve().parents[2] / "benchmarks" / "results"
SUMMARIES = {path.stem: path for path in sorted(RESULTS.glob("**/data/*.json"))}


def test_the_summaries_cover_both_tables() -> None:
    assert {name for name in SUMMARIES if name.startswith("mosb-")} >= {
        "mosb-halfcheetah-medium",
        "mosb-halfcheetah-medium-replay",
        "mosb-hopper-medium",
        "mosb-hopper-medium-replay",
        "mosb-walker2d-medium",
        "mosb-walker2d-medium-replay",
    }
    assert {"halfcheetah-amateur", "halfcheetah-expert", "swimmer-amateur", "swimmer-expert"} <= set(SUMMARIES)


#: Single-agent sets the spread check reads as multi-preference (see sb3_prmorl.settings_from_data): strict, so a
#: check that comes to read them right is noticed. On Hopper medium-replay the misread settings work far better.
MISREAD = {
    "mosb-hopper-medium-replay": "3 trajectories within 75% of the best return sum, one an outlier: 0.186",
    "mosb-walker2d-medium-replay": "6 trajectories within 75% of the best return sum, one at 0.26 (others 0.53-0.60)",
}


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(name, marks=pytest.mark.xfail(strict=True, reason=MISREAD[name])) if name in MISREAD else name
        for name in sorted(SUMMARIES)
    ],
)
def test_each_dataset_gets_its_kind(name: str) -> None:
    returns = np.asarray(json.loads(SUMMARIES[name].read_text())["trajectory_returns"])
    expected = "single-preference" if name.startswith("mosb-") else "multi-preference"
    assert data_kind(returns)[0] == expected
