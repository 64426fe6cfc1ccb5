"""predict takes one observation or a batch, and a preference for all rows or one per row; bad input raises."""

import numpy as np
import pytest

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


@pytest.fixture(scope="module")
def model():
    return PRMORL("MSEPolicy", dataset=tradeoff_dataset(200), seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))


def test_shapes(model):
    action, state = model.predict(np.zeros(2), [0.5, 0.5])
    assert action.shape == (1,) and state is None
    actions, _ = model.predict(np.zeros((7, 2)), [0.5, 0.5])
    assert actions.shape == (7, 1)
    actions, _ = model.predict(np.zeros((3, 2)), np.eye(2)[[0, 1, 0]])
    assert actions.shape == (3, 1)
    assert np.all(np.abs(actions) <= 1)


def test_preference_is_normalised(model):
    obs = np.random.default_rng(0).normal(size=(4, 2))
    np.testing.assert_array_equal(model.predict(obs, [2.0, 2.0])[0], model.predict(obs, [0.5, 0.5])[0])


@pytest.mark.parametrize(
    ("preference", "message"),
    [
        ([1.0], "length 2"),
        ([0.2, 0.3, 0.5], "length 2"),
        ([np.nan, 1.0], "NaN"),
        ([-0.1, 1.1], ">= 0"),
        ([0, 0], "zero"),
    ],
)
def test_bad_preferences_raise(model, preference, message):
    with pytest.raises(ValueError, match=message):
        model.predict(np.zeros(2), preference)


def test_bad_observations_and_weights_raise(model):
    with pytest.raises(ValueError, match="observation must have shape"):
        model.predict(np.zeros(3), [0.5, 0.5])
    with pytest.raises(ValueError, match="3 preferences for 2 observations"):
        model.predict(np.zeros((2, 2)), np.full((3, 2), 0.5))
    with pytest.raises(ValueError, match=r"bc weights must lie in \[0, 1\]"):
        model.predict(np.zeros(2), [0.5, 0.5], bc_weight=1.5)


def test_bc_weight_changes_the_action(model):
    model.learn(200)
    obs = np.random.default_rng(0).normal(size=(8, 2))
    low, _ = model.predict(obs, [1.0, 0.0], bc_weight=0.2)
    high, _ = model.predict(obs, [1.0, 0.0], bc_weight=1.0)
    assert not np.allclose(low, high)
