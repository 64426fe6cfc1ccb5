"""evaluate_pareto_front takes w_bc from the model's adapted table, a float, an array, or the default."""

import numpy as np

from sb3_prmorl.evaluation import default_bc_weight, evaluate_pareto_front
from sb3_prmorl.toy import TOY_ENV_ID, ScriptedModel


class RecordingTable:
    """A stand-in BCWeightTable: w_bc = 0.2 + 0.7 * w_0."""

    def lookup(self, preferences):
        return 0.2 + 0.7 * np.asarray(preferences)[:, 0]


def test_table_float_array_and_default():
    prefs = np.array([[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]])
    model = ScriptedModel()
    default = evaluate_pareto_front(model, TOY_ENV_ID, preferences=prefs, n_episodes=1)
    np.testing.assert_allclose(default.bc_weights, default_bc_weight(model))
    assert default_bc_weight(model) == 0.6
    model.default_bc_weight = 0.45  # a model that names its own default (PRMORL does) keeps it
    np.testing.assert_allclose(evaluate_pareto_front(model, TOY_ENV_ID, preferences=prefs).bc_weights, 0.45)

    model.bc_weights = RecordingTable()
    from_table = evaluate_pareto_front(model, TOY_ENV_ID, preferences=prefs, n_episodes=1)
    np.testing.assert_allclose(from_table.bc_weights, [0.2, 0.55, 0.9])

    fixed = evaluate_pareto_front(model, TOY_ENV_ID, preferences=prefs, n_episodes=1, bc_weight=0.3)
    np.testing.assert_allclose(fixed.bc_weights, 0.3)

    given = np.array([0.25, 0.5, 0.75])
    per_pref = evaluate_pareto_front(model, TOY_ENV_ID, preferences=prefs, n_episodes=1, bc_weight=given)
    np.testing.assert_allclose(per_pref.bc_weights, given)
    # The weights reach the policy: returns follow R_k = H (1 + (1 - w_bc)(2 w_k - 1)) + shared noise.
    spread = per_pref.mean_returns[:, 0] - per_pref.mean_returns[:, 1]
    np.testing.assert_allclose(spread, 10 * (1 - given) * (2 * prefs[:, 0] - 1) * 2, atol=1e-4)
