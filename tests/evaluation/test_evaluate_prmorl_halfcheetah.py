"""A real (untrained) PRMORL model goes through adaptation and evaluation on MO-HalfCheetah-v2."""

import numpy as np

import sb3_prmorl.envs  # noqa: F401  (registers the ids)
from sb3_prmorl.adaptation import BCWeightTable, adapt_bc_weights
from sb3_prmorl.evaluation import evaluate_pareto_front
from sb3_prmorl.prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs
from tests._data_helpers import random_dataset


def test_adapted_table_is_used_by_evaluation_and_predict():
    dataset = random_dataset(lengths=(20, 20), obs_dim=17, act_dim=6)
    dataset.env_id = "MO-HalfCheetah-v2"
    model = PRMORL("MSEPolicy", dataset=dataset, batch_size=8, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    prefs = np.array([[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]])
    table = adapt_bc_weights(model, None, prefs, n_iterations=1, n_trajectories=3, max_steps=5)
    assert isinstance(table, BCWeightTable)
    model.bc_weights = table
    result = evaluate_pareto_front(model, "MO-HalfCheetah-v2", preferences=prefs, n_episodes=2, max_steps=5)
    np.testing.assert_allclose(result.bc_weights, table.weights)
    assert result.episode_returns.shape == (3, 2, 2)
    assert np.all(np.isfinite(result.episode_returns))
    # predict without a bc_weight consults the same table.
    obs = np.zeros((3, 17), dtype=np.float32)
    action, _ = model.predict(obs, prefs)
    np.testing.assert_allclose(action, model.predict_batch(obs, prefs, table.lookup(prefs)), atol=1e-6)
