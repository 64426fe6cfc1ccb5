"""Trained briefly on the embedded data, Diffusion-PRMORL follows the preference on the real MO-HalfCheetah-v2."""

import numpy as np
import pytest

from sb3_prmorl import PRMORL, evaluate_pareto_front

# Each test here trains more than about 1,000 gradient steps.
pytestmark = pytest.mark.slow

PREFERENCES = np.stack([np.linspace(0.0, 1.0, 5), np.linspace(1.0, 0.0, 5)], axis=1)


def front(model: PRMORL):
    return evaluate_pareto_front(
        model, "MO-HalfCheetah-v2", preferences=PREFERENCES, n_episodes=2, max_steps=200, bc_weight=0.5
    )


def test_running_objective_rises_with_its_weight_and_training_beats_the_untrained_front(embedded_dataset):
    # Networks of 2 x 256 instead of the paper's sizes, and 10 candidates instead of 50, keep this test near half a
    # minute on one thread; the learning dynamics are the library's defaults (learning rate 1e-3, an actor update
    # at every critic step). The networks' response to the preference is what is checked, over the whole simplex, so
    # they act at the preference given: acting within the data's range (the default) would flatten it beyond w_1 0.62.
    model = PRMORL(
        "DiffusionPolicy",
        dataset=embedded_dataset,
        seed=0,
        device="cpu",
        n_action_candidates=10,
        act_within_data_preferences=False,
        policy_kwargs={"critic_arch": (256, 256), "actor_kwargs": {"n_steps": 5, "n_layers": 2}},
    )
    untrained = front(model)
    model.learn(1_000)
    trained = front(model)
    # Two episodes of a policy this young are noisy point by point, so compare the two ends of the preferences.
    # Measured (seed 0): running returns 204, 203, 218, 451, 317 and Hv 4.4e5 against 3.0e4 untrained.
    running, energy = trained.mean_returns[:, 0], trained.mean_returns[:, 1]
    assert running[3:].mean() > running[:2].mean() + 100, f"objective 1 does not rise with w_1: {running}"
    assert energy[:2].mean() > energy[3:].mean(), f"objective 2 does not rise with w_2: {energy}"
    assert trained.hypervolume > 5 * untrained.hypervolume, (trained.hypervolume, untrained.hypervolume)
