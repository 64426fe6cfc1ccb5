"""The oracle and fixed methods of adapt_bc_weights."""

import numpy as np
import pytest

from sb3_prmorl.adaptation import adapt_bc_weights
from sb3_prmorl.toy import TOY_ENV_ID, PeakedModel, peak_bc_weight
from tests._counting import count_rollouts


def test_oracle_finds_the_peak_in_batched_rollouts(monkeypatch):
    sizes = count_rollouts(monkeypatch)
    prefs = np.array([[0.0, 1.0], [0.33, 0.67], [0.9, 0.1]])
    table = adapt_bc_weights(PeakedModel(), TOY_ENV_ID, prefs, method="oracle", oracle_episodes=2)
    grid = np.linspace(0.2, 1.0, 20)
    nearest = grid[np.argmin(np.abs(grid[None] - peak_bc_weight(prefs)[:, None]), axis=1)]
    np.testing.assert_allclose(table.weights, nearest)
    assert sizes == [len(prefs) * 20 * 2]
    assert np.shape(table.metadata["utilities"]) == (3, 20)
    # Bounded batches (for memory) give the same answer.
    split = adapt_bc_weights(
        PeakedModel(), TOY_ENV_ID, prefs, method="oracle", oracle_episodes=2, max_batch_episodes=50
    )
    assert sizes[1:] == [50, 50, 20]
    np.testing.assert_array_equal(split.weights, table.weights)


def test_fixed_runs_nothing(monkeypatch):
    sizes = count_rollouts(monkeypatch)
    prefs = np.array([[0.5, 0.5], [1.0, 0.0]])
    np.testing.assert_allclose(adapt_bc_weights(PeakedModel(), None, prefs, method="fixed").weights, 0.6)
    table = adapt_bc_weights(PeakedModel(), TOY_ENV_ID, prefs, method="fixed", fixed_weight=0.3)
    np.testing.assert_allclose(table.weights, 0.3)
    assert sizes == []


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="method must be one of"):
        adapt_bc_weights(PeakedModel(), TOY_ENV_ID, [[0.5, 0.5]], method="grid")
    with pytest.raises(ValueError, match="init_mean"):
        adapt_bc_weights(PeakedModel(), TOY_ENV_ID, [[0.5, 0.5]], init_mean=0.1)
    with pytest.raises(ValueError, match="ratio_clip"):
        adapt_bc_weights(PeakedModel(), TOY_ENV_ID, [[0.5, 0.5]], ratio_clip=1.5)
    with pytest.raises(ValueError, match="n_trajectories >= 2"):
        adapt_bc_weights(PeakedModel(), TOY_ENV_ID, [[0.5, 0.5]], n_trajectories=1)
    # Settings by position would bind to method and seed (as a benchmark once did): only names are taken.
    with pytest.raises(TypeError, match="positional"):
        adapt_bc_weights(PeakedModel(), TOY_ENV_ID, [[0.5, 0.5]], 3, 10)
