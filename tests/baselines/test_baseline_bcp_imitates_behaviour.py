"""BC(P) reproduces the behaviour policy of each preference: a ~ E[clip(w1 - w2 + noise)] on the trade-off task."""

import numpy as np
import pytest

from sb3_prmorl.toy import preference_sweep

# Each test here trains more than about 1,000 gradient steps.
from tests._baseline_helpers import make_baseline

# Each test here trains more than about 1,000 gradient steps.
pytestmark = pytest.mark.slow


def test_bcp_reproduces_the_behaviour_at_each_preference():
    model = make_baseline("BCP", use_dataset_preferences=True)
    model.learn(1500)
    observations, preferences = preference_sweep()
    actions, _ = model.predict(observations, preferences)
    # The behaviour action of tradeoff_dataset (noise 0.4), averaged over its noise.
    noise = 0.4 * np.random.default_rng(2).normal(size=20_000)
    expected = np.clip(preferences[:, :1] - preferences[:, 1:] + noise, -1, 1).mean(axis=1)
    np.testing.assert_allclose(actions.reshape(-1), expected, atol=0.15)


def test_bcp_on_estimated_preferences_moves_with_the_preference():
    model = make_baseline("BCP")
    model.learn(1500)
    observations, preferences = preference_sweep()
    actions = model.predict(observations, preferences)[0].reshape(-1)
    assert np.all(np.diff(actions) > -0.05), actions
    assert actions[0] < -0.7 and actions[-1] > 0.7 and abs(actions[5]) < 0.2, actions
