"""D4RL-style files become MOSB datasets whose speed objective is Gymnasium's own x_velocity."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from sb3_prmorl.data.d4rl import ENV_DT, env_dt, load_d4rl
from tests._data_helpers import save_rollout_d4rl


def _rollout(n_steps: int = 30, seed: int = 0) -> dict[str, np.ndarray]:
    env = gym.make("HalfCheetah-v5", max_episode_steps=12)
    rng = np.random.default_rng(seed)
    rows: dict[str, list] = {
        k: [] for k in ("obs", "next_obs", "act", "rew", "term", "trunc", "qpos", "qvel", "nqpos", "vx")
    }
    obs, _ = env.reset(seed=seed)
    for _ in range(n_steps):
        data = env.unwrapped.data
        rows["qpos"].append(data.qpos.copy())
        rows["qvel"].append(data.qvel.copy())
        action = rng.uniform(-1, 1, size=6).astype(np.float32)
        next_obs, reward, terminated, truncated, info = env.step(action)
        rows["nqpos"].append(env.unwrapped.data.qpos.copy())
        for key, value in (("obs", obs), ("next_obs", next_obs), ("act", action), ("rew", reward)):
            rows[key].append(value)
        rows["term"].append(terminated)
        rows["trunc"].append(truncated)
        rows["vx"].append(info["x_velocity"])
        obs = next_obs
        if terminated or truncated:
            obs, _ = env.reset()
    env.close()
    return {key: np.array(value) for key, value in rows.items()}


def _save(path, rows, with_next_observations=True, with_next_qpos=False):
    return save_rollout_d4rl(path, rows, "HalfCheetah-v5", with_next_observations, with_next_qpos)


def test_speed_objective_matches_x_velocity(tmp_path):
    rows = _rollout()
    dataset = load_d4rl(_save(tmp_path / "d.hdf5", rows, with_next_qpos=True))
    np.testing.assert_allclose(dataset.rewards[:, 0], rows["vx"] + 1.0, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(dataset.rewards[:, 1], 5.0 - np.sum(rows["act"] ** 2, axis=1), rtol=1e-5)
    # qvel[0] (the velocity at the end of a step) is not what the env reports.
    assert np.abs(rows["qvel"][1:, 0] - rows["vx"][:-1]).max() > 1e-3
    assert dataset.trajectory_lengths.tolist() == [12, 12, 6]
    assert dataset.timeouts[[11, 23, 29]].all() and not dataset.terminals.any()


def test_without_next_qpos_only_trajectory_ends_are_approximated(tmp_path):
    rows = _rollout()
    dataset = load_d4rl(_save(tmp_path / "d.hdf5", rows))
    inner = np.ones(30, dtype=bool)
    inner[[11, 23, 29]] = False
    np.testing.assert_allclose(dataset.rewards[inner, 0], rows["vx"][inner] + 1.0, rtol=1e-5, atol=1e-5)
    assert dataset.metadata["x_velocity_qvel_fallback_steps"] == 3


def test_without_next_observations_timed_out_last_rows_are_dropped(tmp_path):
    rows = _rollout()
    dataset = load_d4rl(_save(tmp_path / "d.hdf5", rows, with_next_observations=False))
    assert dataset.trajectory_lengths.tolist() == [11, 11, 5]
    np.testing.assert_allclose(dataset.next_observations[:11], rows["obs"][1:12], rtol=1e-6)
    assert dataset.timeouts[np.cumsum(dataset.trajectory_lengths) - 1].all()


@pytest.mark.parametrize(
    "body,gym_id",
    [
        ("halfcheetah", "HalfCheetah-v5"),
        ("hopper", "Hopper-v5"),
        ("walker2d", "Walker2d-v5"),
        ("swimmer", "Swimmer-v5"),
        ("ant", "Ant-v5"),
    ],
)
def test_step_lengths_match_gymnasium(body, gym_id):
    env = gym.make(gym_id)
    assert ENV_DT[body] == pytest.approx(env.unwrapped.dt)
    assert env_dt(f"{body}-medium-v2") == ENV_DT[body]
    env.close()
