"""evaluate_pareto_front rolls every preference out in one batch and reports the front and its metrics."""

import numpy as np
import pytest

from sb3_prmorl.evaluation import evaluate_pareto_front
from sb3_prmorl.metrics import hypervolume
from sb3_prmorl.toy import TOY_ENV_ID, TOY_HORIZON, ScriptedModel


def test_paper_grid_one_predict_per_step_and_known_returns():
    model = ScriptedModel()
    result = evaluate_pareto_front(model, TOY_ENV_ID, n_episodes=3, bc_weight=0.5, seed=1)
    assert result.preferences.shape == (101, 2)
    assert result.episode_returns.shape == (101, 3, 2)
    # One batched predict per time step, covering all 101 x 3 episodes.
    assert model.calls == [303] * TOY_HORIZON
    np.testing.assert_array_equal(result.episode_lengths, np.full((101, 3), TOY_HORIZON))
    # R_k = H * (1 + (1 - w_bc)(2 w_k - 1)) + H * noise * level; the noise is shared by both objectives.
    expected = TOY_HORIZON * (1.0 + 0.5 * (2.0 * result.preferences - 1.0))
    noise = result.mean_returns - expected
    np.testing.assert_allclose(noise[:, 0], noise[:, 1], atol=1e-4)
    assert np.abs(noise).max() <= TOY_HORIZON * 0.1 + 1e-4
    np.testing.assert_allclose(result.bc_weights, 0.5)
    assert result.hypervolume == pytest.approx(hypervolume(result.mean_returns, [0.0, 0.0]))
    assert result.expected_utility == pytest.approx(np.mean(np.sum(result.preferences * result.mean_returns, axis=1)))


def test_same_seed_same_result_and_per_preference_seeds():
    model = ScriptedModel()
    prefs = np.array([[0.2, 0.8], [0.7, 0.3]])
    first = evaluate_pareto_front(model, TOY_ENV_ID, preferences=prefs, n_episodes=2, bc_weight=0.3, seed=4)
    again = evaluate_pareto_front(model, TOY_ENV_ID, preferences=prefs, n_episodes=2, bc_weight=0.3, seed=4)
    np.testing.assert_array_equal(first.episode_returns, again.episode_returns)
    other = evaluate_pareto_front(model, TOY_ENV_ID, preferences=prefs, n_episodes=2, bc_weight=0.3, seed=5)
    assert not np.array_equal(first.episode_returns, other.episode_returns)
    # A preference's episodes depend on its index, not on how many preferences follow it.
    alone = evaluate_pareto_front(model, TOY_ENV_ID, preferences=prefs[:1], n_episodes=2, bc_weight=0.3, seed=4)
    np.testing.assert_array_equal(alone.episode_returns[0], first.episode_returns[0])


def test_bad_input_is_named():
    model = ScriptedModel()
    with pytest.raises(ValueError, match="one entry per preference"):
        evaluate_pareto_front(model, TOY_ENV_ID, preferences=[[0.5, 0.5]], bc_weight=np.ones(3) / 2)
    with pytest.raises(ValueError, match="length 2"):
        evaluate_pareto_front(model, TOY_ENV_ID, preferences=[[0.2, 0.3, 0.5]])
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        evaluate_pareto_front(model, TOY_ENV_ID, preferences=[[0.5, 0.5]], bc_weight=1.5)
    with pytest.raises(ValueError, match="n_episodes"):
        evaluate_pareto_front(model, TOY_ENV_ID, n_episodes=0)
