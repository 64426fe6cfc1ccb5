"""PRMORL.adapt_weight: Algorithm 2 on a trained model; predict then uses the adapted weights; save/load keeps them."""

import numpy as np
import pytest

from sb3_prmorl import PRMORL, MODataset
from sb3_prmorl.rollout import run_episodes
from sb3_prmorl.toy import TOY_ENV_ID, small_policy_kwargs


@pytest.fixture(scope="module")
def model():
    rng = np.random.default_rng(0)
    batch = run_episodes(TOY_ENV_ID, lambda obs, idx: rng.uniform(-1, 1, (len(obs), 2)), seeds=range(40), record=True)
    dataset = MODataset.from_trajectories(batch.trajectories, env_id=TOY_ENV_ID)
    model = PRMORL("MSEPolicy", dataset=dataset, batch_size=64, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    return model.learn(100)


def test_adapted_weights_are_used_and_saved(model, tmp_path):
    preferences = np.array([[0.2, 0.8], [0.7, 0.3]])
    weights = model.adapt_weight(TOY_ENV_ID, preferences, n_iterations=2, n_trajectories=3)
    assert weights.shape == (2,) and np.all((weights >= model.bc_weight_min) & (weights <= 1))
    np.testing.assert_allclose(model.bc_weights.lookup(preferences), weights)

    obs = np.zeros((2, 2), dtype=np.float32)
    adapted, _ = model.predict(obs, preferences)
    explicit, _ = model.predict(obs, preferences, bc_weight=weights)
    np.testing.assert_array_equal(adapted, explicit)

    # A later adaptation at another preference keeps the earlier ones.
    model.adapt_weight(TOY_ENV_ID, [0.5, 0.5], method="fixed", fixed_weight=0.9)
    assert len(model.bc_weights) == 3
    np.testing.assert_allclose(model.bc_weights.lookup([0.5, 0.5]), [0.9])

    model.save(tmp_path / "adapted.zip")
    loaded = PRMORL.load(tmp_path / "adapted.zip")
    np.testing.assert_array_equal(loaded.bc_weights.weights, model.bc_weights.weights)
    np.testing.assert_array_equal(loaded.predict(obs, preferences)[0], model.predict(obs, preferences)[0])


def test_replace_drops_earlier_weights(model):
    model.bc_weights = None
    model.adapt_weight(TOY_ENV_ID, [[0.2, 0.8], [0.7, 0.3]], method="fixed", fixed_weight=0.9)
    model.adapt_weight(TOY_ENV_ID, [0.5, 0.5], method="fixed", fixed_weight=0.4, replace=True)
    np.testing.assert_array_equal(model.bc_weights.preferences, [[0.5, 0.5]])
    np.testing.assert_allclose(model.bc_weights.weights, [0.4])


def test_oracle_picks_a_grid_weight(model):
    model.bc_weights = None
    weights = model.adapt_weight(TOY_ENV_ID, [[1.0, 0.0]], method="oracle", oracle_grid_size=4, oracle_episodes=2)
    assert np.isclose(weights, np.linspace(model.bc_weight_min, 1.0, 4)).any()
