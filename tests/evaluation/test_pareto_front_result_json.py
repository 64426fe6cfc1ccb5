"""ParetoFrontResult round-trips through JSON text and through an atomically written file."""

import numpy as np
import pytest

from sb3_prmorl.evaluation import ParetoFrontResult, evaluate_pareto_front
from sb3_prmorl.toy import TOY_ENV_ID, ScriptedModel


def assert_same(a: ParetoFrontResult, b: ParetoFrontResult) -> None:
    for name in ("preferences", "episode_returns", "mean_returns", "front", "bc_weights", "ref_point"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    metrics = ("hypervolume", "sparsity", "expected_utility", "expected_utility_max")
    assert [getattr(a, name) for name in metrics] == [getattr(b, name) for name in metrics]
    assert a.metadata == b.metadata
    np.testing.assert_array_equal(a.episode_lengths, b.episode_lengths)


def test_round_trip(tmp_path):
    prefs = np.array([[0.0, 1.0], [0.3, 0.7], [1.0, 0.0]])
    result = evaluate_pareto_front(ScriptedModel(), TOY_ENV_ID, preferences=prefs, n_episodes=2, ref_point=[1.0, 1.0])
    path = tmp_path / "sub" / "front.json"
    text = result.to_json(path)
    assert path.read_text() == text
    assert [p.name for p in path.parent.iterdir()] == ["front.json"]  # no temporary file left behind
    assert_same(ParetoFrontResult.from_json(path), result)
    assert_same(ParetoFrontResult.from_json(text), result)
    assert ParetoFrontResult.from_json(text).metadata["env_id"] == TOY_ENV_ID


def test_file_without_expected_utility_max_reads():
    # Files written before expected_utility_max existed lack the key; it is derived from preferences and front.
    prefs = np.array([[1.0, 0.0], [0.0, 1.0]])
    result = evaluate_pareto_front(ScriptedModel(), TOY_ENV_ID, preferences=prefs, n_episodes=1)
    data = result.to_dict()
    assert data["expected_utility_max"] == result.expected_utility_max
    del data["expected_utility_max"]
    assert_same(ParetoFrontResult.from_dict(data), result)


def test_missing_file_and_keys_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="no ParetoFrontResult"):
        ParetoFrontResult.from_json(tmp_path / "absent.json")
    with pytest.raises(ValueError, match="missing keys"):
        ParetoFrontResult.from_json('{"preferences": []}')
