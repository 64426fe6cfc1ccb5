"""collect_mosb writes a D4RL-layout file that load_d4rl turns back into the env's own vector rewards."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from sb3_prmorl.data.d4rl import D4RL_KEYS, load_d4rl
from sb3_prmorl.data.mosb import SACRecipe, collect_mosb, collect_mosb_datasets

TINY_SAC = {"learning_starts": 100, "batch_size": 32, "policy_kwargs": {"net_arch": [32, 32]}}


def _check(path, env_id, n_rows):
    with h5py.File(path) as file:
        assert all(key in file for key in D4RL_KEYS)
        objectives = file["infos/objectives"][()]
        scalar = file["rewards"][()]
        assert file.attrs["env_id"] == env_id
    dataset = load_d4rl(path)
    assert dataset.env_id == env_id and dataset.n_transitions == n_rows == len(scalar)
    # The converter's recomputed [vx + 1, 5 - |a|^2] is exactly what the env returned.
    np.testing.assert_allclose(dataset.rewards, objectives, rtol=1e-5, atol=1e-5)
    assert dataset.metadata["x_velocity_qvel_fallback_steps"] == 0
    ends = np.cumsum(dataset.trajectory_lengths) - 1
    assert (dataset.terminals | dataset.timeouts)[ends].all()
    return dataset


def test_all_kinds_from_one_agent(tmp_path):
    paths = collect_mosb_datasets(
        "MOSB-HalfCheetah-v5",
        tmp_path,
        recipe=SACRecipe(train_timesteps=150, n_steps=120, expert_timesteps=200, sac_kwargs=TINY_SAC),
    )
    assert sorted(paths) == ["medium", "medium-expert", "medium-replay"]
    medium = _check(paths["medium"], "MOSB-HalfCheetah-v5", 120)
    replay = _check(paths["medium-replay"], "MOSB-HalfCheetah-v5", 150)
    mixed = _check(paths["medium-expert"], "MOSB-HalfCheetah-v5", 240)
    # The 1000-step episodes are cut by the collection: one medium and one expert trajectory.
    assert mixed.trajectory_lengths.tolist() == [120, 120]
    np.testing.assert_array_equal(mixed.observations[:120], medium.observations)
    assert not np.array_equal(mixed.actions[120:], medium.actions)
    assert replay.metadata["file_metadata"]["kind"] == "medium-replay"


def test_medium_replay_is_the_training_buffer(tmp_path):
    # Hopper falls over under an untrained SAC, so the buffer holds true terminals.
    path = collect_mosb(
        "MOSB-Hopper-v5", "medium-replay", tmp_path / "d.hdf5", SACRecipe(train_timesteps=200, sac_kwargs=TINY_SAC)
    )
    dataset = _check(path, "MOSB-Hopper-v5", 200)
    assert dataset.terminals.sum() >= 2


def test_medium_training_stops_at_the_target_return(tmp_path):
    # Any return reaches -inf: training stops at the first evaluation, and the file records where and why.
    path = collect_mosb(
        "MOSB-HalfCheetah-v5",
        "medium-replay",
        tmp_path / "d.hdf5",
        SACRecipe(
            train_timesteps=400,
            sac_kwargs=TINY_SAC,
            env_kwargs={"max_episode_steps": 20},
            target_return=-np.inf,
            eval_every=150,
        ),
    )
    dataset = _check(path, "MOSB-HalfCheetah-v5", 150)
    metadata = dataset.metadata["file_metadata"]
    assert metadata["train_timesteps"] == 150 and metadata["train_timesteps_cap"] == 400
    assert [row["timesteps"] for row in metadata["evaluations"]] == [150]
    assert metadata["eval_every"] == 150 and metadata["env_kwargs"] == {"max_episode_steps": "20"}


def test_recipe_refuses_bad_budgets():
    with pytest.raises(ValueError, match="train_timesteps and n_steps"):
        SACRecipe(train_timesteps=0)
    with pytest.raises(ValueError, match="eval_every"):
        SACRecipe(target_return=100.0, eval_every=0)
    assert SACRecipe(train_timesteps=10).expert_budget == 50


def test_three_objective_hopper_data_train_adapt_and_evaluate(tmp_path):
    from sb3_prmorl import PRMORL, evaluate_pareto_front
    from sb3_prmorl.preferences import simplex_lattice
    from sb3_prmorl.toy import small_policy_kwargs

    path = collect_mosb(
        "MO-Hopper-3obj-v5", "medium-replay", tmp_path / "h.hdf5", SACRecipe(train_timesteps=300, sac_kwargs=TINY_SAC)
    )
    dataset = load_d4rl(path)
    with h5py.File(path) as file:
        stored = file["infos/objectives"][()]
    # Three stored objectives are read as they are; the MOSB recomputation stays available.
    assert dataset.n_objectives == 3 and dataset.env_id == "MO-Hopper-3obj-v5"
    np.testing.assert_allclose(dataset.rewards, stored)
    assert load_d4rl(path, objectives="mosb").n_objectives == 2
    assert dataset.metadata["file_metadata"]["behaviour"].startswith("stable_baselines3.SAC")
    assert dataset.metadata["file_metadata"]["train_timesteps"] == 300

    model = PRMORL("MSEPolicy", dataset=dataset, batch_size=32, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    model.learn(20)
    lattice = simplex_lattice(3, 2)
    model.adapt_weight(preference=lattice, n_iterations=1, n_trajectories=2, max_steps=15)
    # Between the adapted lattice points w_bc is the barycentric mix of the triangle's corners.
    corners = model.bc_weights_for(lattice[[0, 1, 3]])
    inside = (lattice[0] + lattice[1] + lattice[3]) / 3
    np.testing.assert_allclose(model.bc_weights_for(inside[None]), [corners.mean()])
    result = evaluate_pareto_front(model, preferences=lattice, n_episodes=1, max_steps=15)
    assert result.mean_returns.shape == (6, 3) and np.isfinite(result.hypervolume)
    assert np.isfinite(result.sparsity) and np.isfinite(result.expected_utility)


def test_three_objective_hopper_data_read_as_mosb_hopper_match_that_env(tmp_path):
    from sb3_prmorl.envs import make_env

    path = collect_mosb(
        "MO-Hopper-3obj-v5", "medium-replay", tmp_path / "h.hdf5", SACRecipe(train_timesteps=150, sac_kwargs=TINY_SAC)
    )
    dataset = load_d4rl(path, env_id="MOSB-Hopper-v5", objectives="mosb")
    with h5py.File(path) as file:
        qpos, qvel, actions = file["infos/qpos"][()], file["infos/qvel"][()], file["actions"][()]
    env = make_env("MOSB-Hopper-v5")
    env.reset(seed=0)
    stepped = []
    for state_qpos, state_qvel, action in zip(qpos, qvel, actions, strict=True):
        env.unwrapped.set_state(state_qpos, state_qvel)
        stepped.append(env.step(action)[1])
    # The same Hopper-v5 body, so the MOSB env's own rewards are the recomputed objectives of the 3-objective data.
    assert dataset.env_id == "MOSB-Hopper-v5" and dataset.n_objectives == 2
    np.testing.assert_allclose(dataset.rewards, np.array(stepped), rtol=1e-5, atol=1e-5)
