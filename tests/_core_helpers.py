"""Test helpers around the toy tasks of :mod:`sb3_prmorl.toy`: a small saved model, and prediction equality."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch as th

from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


def small_model_file(path: Path, policy: str = "MSEPolicy") -> Path:
    """Save an untrained small PRMORL model on :func:`tradeoff_dataset` to ``path``."""
    from sb3_prmorl import PRMORL

    PRMORL(policy, dataset=tradeoff_dataset(50), seed=0, policy_kwargs=small_policy_kwargs(policy)).save(path)
    return path


def assert_same_predictions(model: Any, loaded: Any, observations: np.ndarray, preferences: np.ndarray) -> None:
    """Two models act alike, deterministically and stochastically (from the same torch seed)."""
    for deterministic in (True, False):
        th.manual_seed(5)
        expected, _ = model.predict(observations, preferences, deterministic=deterministic)
        th.manual_seed(5)
        actual, _ = loaded.predict(observations, preferences, deterministic=deterministic)
        np.testing.assert_array_equal(actual, expected)
