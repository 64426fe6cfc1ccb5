"""Trained on the embedded data, MSE-PRMORL follows the preference on the real MO-HalfCheetah-v2."""

import numpy as np
import pytest

from sb3_prmorl import PRMORL, evaluate_pareto_front
from sb3_prmorl.metrics import hypervolume

# Each test here trains more than about 1,000 gradient steps.
pytestmark = pytest.mark.slow


def test_running_objective_rises_with_its_weight_and_the_front_beats_any_single_preference(embedded_dataset):
    dataset = embedded_dataset
    # Networks of 2 x 256 instead of 3 x 400 keep this test near half a minute on one thread; the learning
    # dynamics are the library's defaults. Measured: seeds 0/1/2 give objective-1 returns rising over the five
    # preferences (229 -> 878) and a front Hv 1.2x that of the best single preference.
    widths = (256, 256)
    model = PRMORL(
        "MSEPolicy",
        dataset=dataset,
        seed=0,
        device="cpu",
        policy_kwargs={"critic_arch": widths, "actor_kwargs": {"net_arch": widths}},
    )
    model.learn(2_000)
    preferences = np.stack([np.linspace(0.0, 1.0, 5), np.linspace(1.0, 0.0, 5)], axis=1)
    result = evaluate_pareto_front(
        model, "MO-HalfCheetah-v2", preferences=preferences, n_episodes=2, max_steps=200, bc_weight=0.5
    )
    running = result.mean_returns[:, 0]
    assert np.all(np.diff(running) > 0), f"objective 1 does not rise with w_1: {running}"
    assert running[-1] - running[0] > 300
    best_single = max(hypervolume(point[None], np.zeros(2)) for point in result.mean_returns)
    assert result.hypervolume > 1.1 * best_single
