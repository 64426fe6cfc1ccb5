"""``PRMORL.predict_values`` gives the critic's vector value, and after learning it matches known returns."""

import numpy as np
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset, tradeoff_rewards


def _model(steps: int) -> PRMORL:
    model = PRMORL(
        "MSEPolicy",
        dataset=tradeoff_dataset(n_trajectories=500),
        batch_size=64,
        seed=0,
        policy_kwargs=small_policy_kwargs("MSEPolicy"),
    )
    if steps:
        model.learn(steps)
    return model


def test_values_are_the_pessimistic_critics_vector():
    model = _model(0)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(6, 2)).astype(np.float32)
    actions = rng.uniform(-1, 1, size=(6, 1)).astype(np.float32)
    prefs = rng.dirichlet(np.ones(2), size=6).astype(np.float32)
    weights = np.full(6, 0.3, np.float32)
    values = model.predict_values(obs, actions, prefs, weights)
    with th.no_grad():
        conditions = model._conditions(
            model.policy.normalize_observation(th.as_tensor(obs)), th.as_tensor(prefs), th.as_tensor(weights)
        )
        every = model.critic(th.cat((conditions, th.as_tensor(actions)), dim=1)).numpy()  # (critics, batch, obj)
    scalar = (every * prefs).sum(axis=-1)
    expected = every[scalar.argmin(axis=0), np.arange(6)]
    assert values.shape == (6, 2)
    np.testing.assert_allclose(values, expected, rtol=1e-6)
    assert not np.allclose(every[0], every[1])  # two different critics, so the choice is tested


def test_learned_values_match_the_one_step_returns():
    model = _model(1500)
    actions = np.linspace(-1, 1, 21, dtype=np.float32)[:, None]
    obs = np.zeros((21, 2), np.float32)
    prefs = np.full((21, 2), 0.5, np.float32)
    values = model.predict_values(obs, actions, prefs, np.full(21, 0.5, np.float32))
    truth = tradeoff_rewards(actions)  # one-step episodes: Q(s, a) is the reward itself
    error = np.abs(values - truth).mean()
    assert error < 0.25 * np.abs(truth).mean(), (error, values.round(2).tolist())
    untrained = np.abs(_model(0).predict_values(obs, actions, prefs, np.full(21, 0.5, np.float32)) - truth).mean()
    assert error < 0.5 * untrained
