"""time_to_b.py adapts w_bc at the grid ``--adapt-preferences`` asks for, and at the evaluation grid without it; its
``--learning-rate`` reaches the model."""

from __future__ import annotations

import argparse
from types import SimpleNamespace

import numpy as np
import pytest
import time_to_b

from sb3_prmorl import PRMORL


def _args(**kwargs) -> argparse.Namespace:
    return argparse.Namespace(**{
        "policy": "MSEPolicy", "bf16": False, "candidates": 50, "adapt_candidates": None, "every": 4, "max_steps": 8,
        "adapt_preferences": None, "compile": False, "learning_rate": None, **kwargs,
    })  # fmt: skip


@pytest.mark.parametrize("n_preferences", [None, 5])
def test_adaptation_runs_at_the_requested_grid(embedded_dataset, monkeypatch, n_preferences) -> None:
    asked = []
    monkeypatch.setattr(PRMORL, "adapt_weight", lambda self, preference=None, **kwargs: asked.append(preference))
    # A front above any B stops the run at its first check.
    monkeypatch.setattr(time_to_b, "evaluate_pareto_front", lambda model, seed: SimpleNamespace(hypervolume=np.inf))
    run = time_to_b.time_to_b(embedded_dataset, 0, 1.0, _args(adapt_preferences=n_preferences))
    assert [c["step"] for c in run["checkpoints"]] == [4]
    if n_preferences is None:
        assert asked == [None]  # adapt_weight's own default: the 101-point evaluation grid
    else:
        w_0 = np.linspace(0.0, 1.0, 5)
        np.testing.assert_allclose(asked[0], np.stack((w_0, 1.0 - w_0), axis=1))


@pytest.mark.parametrize("learning_rate", [None, 1e-3])
def test_the_learning_rate_reaches_the_model(embedded_dataset, monkeypatch, learning_rate) -> None:
    rates = []
    monkeypatch.setattr(PRMORL, "adapt_weight", lambda self, **kwargs: rates.append(self.learning_rate))
    monkeypatch.setattr(time_to_b, "evaluate_pareto_front", lambda model, seed: SimpleNamespace(hypervolume=np.inf))
    time_to_b.time_to_b(embedded_dataset, 0, 1.0, _args(learning_rate=learning_rate))
    assert rates == [3e-4 if learning_rate is None else learning_rate]  # None: the MSE policy's default
