"""With 3 objectives the evaluation grid is the integer simplex lattice and the metrics follow its returns."""

import numpy as np
import pytest

from sb3_prmorl.evaluation import evaluate_pareto_front
from sb3_prmorl.metrics import hypervolume, sparsity
from sb3_prmorl.preferences import evaluation_preferences
from sb3_prmorl.toy import TOY_ENV_ID, TOY_HORIZON, ScriptedModel


def test_three_objective_lattice():
    model = ScriptedModel(n_objectives=3)
    result = evaluate_pareto_front(model, TOY_ENV_ID, n_episodes=1, bc_weight=0.5, env_kwargs={"n_objectives": 3})
    np.testing.assert_array_equal(result.preferences, evaluation_preferences(3))
    assert result.mean_returns.shape == (len(evaluation_preferences(3)), 3)
    assert model.calls == [len(result.preferences)] * TOY_HORIZON
    assert result.hypervolume == pytest.approx(hypervolume(result.mean_returns, np.zeros(3)))
    assert result.sparsity == pytest.approx(sparsity(result.mean_returns))
