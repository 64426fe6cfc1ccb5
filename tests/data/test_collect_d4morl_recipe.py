"""collect_d4morl follows PEDA's recipe: nearest policy, expert deterministic, amateur 0.35 / U(0.35, 1.65)."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_prmorl.data.collect import collect_d4morl, sample_collectable_preferences
from sb3_prmorl.data.pgmorl import load_pgmorl_policies
from tests._data_helpers import write_policy_folder

ENV_ID, OBS_DIM, ACT_DIM, STEPS = "MO-HalfCheetah-v2", 17, 6, 15


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    path = tmp_path_factory.mktemp("pgmorl") / "HalfCheetah-v2"
    write_policy_folder(path, 5, OBS_DIM, ACT_DIM, output_scale=1 / 16)
    return path


def _deterministic_actions(folder, dataset):
    policies = load_pgmorl_policies(folder)
    per_step_policy = np.repeat(policies.nearest_policy(dataset.behaviour_preferences), dataset.trajectory_lengths)
    return policies.act(dataset.observations, per_step_policy)


def test_expert_is_the_nearest_policys_deterministic_action(folder):
    preferences = np.array([[0.2, 0.8], [0.5, 0.5], [0.9, 0.1]])
    dataset = collect_d4morl(ENV_ID, folder, 3, quality="expert", preferences=preferences, max_steps=STEPS)
    assert dataset.n_trajectories == 3 and dataset.trajectory_lengths.tolist() == [STEPS] * 3
    np.testing.assert_allclose(dataset.behaviour_preferences, preferences, rtol=1e-6)
    np.testing.assert_allclose(dataset.actions, _deterministic_actions(folder, dataset), atol=1e-6)
    assert dataset.timeouts[np.cumsum(dataset.trajectory_lengths) - 1].all()
    assert dataset.metadata["quality"] == "expert" and len(dataset.metadata["env_seeds"]) == 3


def test_amateur_scales_the_deterministic_action(folder):
    dataset = collect_d4morl(ENV_ID, folder, 12, quality="amateur", seed=3, max_steps=STEPS)
    deterministic = _deterministic_actions(folder, dataset)
    unchanged = np.all(np.abs(dataset.actions - deterministic) < 1e-6, axis=1)
    # 180 steps, probability 0.35: the count lies far inside these bounds (more than 4 sigma).
    assert 0.2 < unchanged.mean() < 0.5
    inside = np.abs(deterministic) > 0.05
    ratios = np.where(inside, dataset.actions / np.where(inside, deterministic, 1.0), np.nan)[~unchanged]
    scale = np.nanmax(ratios, axis=1)  # a clipped dimension has a smaller ratio than the scale
    assert np.all((scale >= 0.35 - 1e-4) & (scale <= 1.65 + 1e-4))
    # One scalar per step: every unclipped dimension has the same ratio.
    unclipped = np.abs(dataset.actions[~unchanged]) < 1 - 1e-6
    np.testing.assert_allclose(
        np.where(unclipped & inside[~unchanged], ratios, scale[:, None]),
        scale[:, None] * np.ones((1, ACT_DIM)),
        rtol=1e-3,
    )


def test_same_seed_same_data(folder):
    first = collect_d4morl(ENV_ID, folder, 4, quality="amateur", seed=7, max_steps=STEPS)
    second = collect_d4morl(ENV_ID, folder, 4, quality="amateur", seed=7, max_steps=STEPS)
    np.testing.assert_array_equal(first.actions, second.actions)
    np.testing.assert_array_equal(first.behaviour_preferences, second.behaviour_preferences)


def test_uniform_preferences_stay_within_the_policies_range():
    normalised = np.array([[0.2, 0.8], [0.6, 0.4], [0.3, 0.7]])
    preferences = sample_collectable_preferences(normalised, 500, np.random.default_rng(0))
    assert preferences.shape == (500, 2)
    np.testing.assert_allclose(preferences.sum(axis=1), 1.0)
    assert preferences[:, 0].min() >= 0.2 and preferences[:, 0].max() <= 0.6
    # Flat Dirichlet restricted to an interval: uniform on it, so the mean sits near its middle.
    assert abs(preferences[:, 0].mean() - 0.4) < 0.03


def test_swimmer_amateur_takes_random_actions_instead_of_deterministic_ones(tmp_path):
    path = tmp_path / "Swimmer-v2"
    write_policy_folder(path, 3, 8, 2, output_scale=1 / 16)
    dataset = collect_d4morl("MO-Swimmer-v2", path, 8, quality="amateur", seed=1, max_steps=STEPS)
    deterministic = _deterministic_actions(path, dataset)
    unchanged = np.all(np.abs(dataset.actions - deterministic) < 1e-6, axis=1)
    assert unchanged.mean() < 0.05
    # The random branch draws each dimension independently, so the two ratios differ there.
    ratios = dataset.actions / deterministic
    assert 0.2 < np.mean(np.abs(ratios[:, 0] - ratios[:, 1]) > 1e-3) < 0.5


def test_a_folder_for_another_env_is_refused(folder):
    with pytest.raises(ValueError, match=r"take 17 observations.*MO-Swimmer-v2 has observation shape \(8,\)"):
        collect_d4morl("MO-Swimmer-v2", folder, 2)
