"""The gradient method of adapt_bc_weights: one batched rollout per iteration, mu moving towards the peak."""

import numpy as np

from sb3_prmorl.adaptation import BCWeightTable, adapt_bc_weights
from sb3_prmorl.toy import TOY_ENV_ID, TOY_HORIZON, PeakedModel, ScriptedModel, peak_bc_weight
from tests._counting import count_rollouts


def test_one_batched_rollout_per_iteration(monkeypatch):
    sizes = count_rollouts(monkeypatch)
    model = PeakedModel()
    prefs = np.array([[0.1, 0.9], [0.3, 0.7], [0.8, 0.2], [1.0, 0.0]])
    start = 0.55
    table = adapt_bc_weights(model, TOY_ENV_ID, prefs, init_mean=start, seed=3)
    assert isinstance(table, BCWeightTable)
    # Algorithm 2's defaults: 3 iterations, each one batched rollout of all preferences x 10 trajectories.
    assert sizes == [len(prefs) * 10] * 3
    assert model.calls == [len(prefs) * 10] * (3 * TOY_HORIZON)
    history = table.metadata["history"]
    assert len(history["mean"]) == 4 and history["mean"][0] == [start] * len(prefs)
    np.testing.assert_allclose(history["mean"][-1], table.weights)
    assert np.all((table.weights >= model.bc_weight_min) & (table.weights <= 1.0))


def test_mu_moves_towards_the_peak():
    prefs = np.array([[0.1, 0.9], [0.3, 0.7], [0.8, 0.2], [1.0, 0.0]])
    peaks = peak_bc_weight(prefs)  # 0.35, 0.45, 0.7, 0.8
    start = 0.55
    # Ten iterations rather than three: with 10 noisy trajectories each, three can overshoot a sharp peak.
    table = adapt_bc_weights(PeakedModel(), TOY_ENV_ID, prefs, n_iterations=10, init_mean=start, seed=3)

    distance = np.abs(table.weights - peaks)
    assert np.all(distance < np.abs(start - peaks))
    assert distance.sum() < 0.5 * np.abs(start - peaks).sum()
    # The spread narrows as the search settles.
    assert np.all(np.array(table.metadata["history"]["std"][-1]) < 0.2)


def test_reproducible_for_a_seed():
    prefs = np.array([[0.2, 0.8], [0.9, 0.1]])
    first = adapt_bc_weights(PeakedModel(), TOY_ENV_ID, prefs, n_iterations=2, seed=7)
    again = adapt_bc_weights(PeakedModel(), TOY_ENV_ID, prefs, n_iterations=2, seed=7)
    np.testing.assert_array_equal(first.weights, again.weights)


class RisingModel(ScriptedModel):
    """Acts ``a = w_bc`` on every objective: the utility rises all the way to ``w_bc = 1``."""

    def action(self, preferences: np.ndarray, bc_weights: np.ndarray) -> np.ndarray:
        return np.repeat(bc_weights[:, None], self.n_objectives, axis=1)


def test_the_defaults_reach_a_best_weight_at_the_end_of_the_range():
    # The paper's budget (3 iterations of 10 trajectories) from the default start 0.5 reaches w_bc = 1 when the
    # utility rises to it, as on MOSB Walker2d medium-replay; a clipped ratio stops near 0.9.
    prefs = np.array([[0.1, 0.9], [0.5, 0.5], [0.9, 0.1]])
    for seed in range(3):
        table = adapt_bc_weights(RisingModel(), TOY_ENV_ID, prefs, seed=seed)
        assert np.all(table.weights > 0.99), (seed, table.weights)
