"""MORvS(P) acts for the target preference: on the trade-off task its action rises with w1 across the range."""

import numpy as np
import pytest

from sb3_prmorl.toy import preference_sweep

# Each test here trains more than about 1,000 gradient steps.
from tests._baseline_helpers import make_baseline

# Each test here trains more than about 1,000 gradient steps.
pytestmark = pytest.mark.slow


def test_morvs_action_moves_with_the_preference():
    model = make_baseline("MORvS")
    model.learn(1500)
    observations, preferences = preference_sweep()
    actions = model.predict(observations, preferences)[0].reshape(-1)
    assert np.all(np.diff(actions) > -0.05), actions
    assert actions[0] < -0.7 and actions[-1] > 0.7 and abs(actions[5]) < 0.2, actions


def test_morvs_targets_follow_the_data():
    model = make_baseline("MORvS")
    _, preferences = preference_sweep()
    targets = model.per_step_targets(preferences)
    # Objective 1 is -(a - 1)^2: near 0 where w1 = 1, near -4 where w1 = 0 (a linear fit, so only roughly);
    # objective 2 mirrors it.
    assert np.all(np.diff(targets[:, 0]) > 0) and np.all(np.diff(targets[:, 1]) < 0), targets
    assert targets[-1, 0] - targets[0, 0] > 2.5 and targets[0, 1] - targets[-1, 1] > 2.5, targets
    model.target_return_scale = 2.0
    np.testing.assert_allclose(model.per_step_targets(preferences), 2.0 * targets, rtol=1e-6)
