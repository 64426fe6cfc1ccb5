"""The "mujoco" backend (batched mujoco.rollout) reproduces the "gymnasium" backend bit for bit."""

import numpy as np
import pytest

from sb3_prmorl.rollout import run_episodes


def _linear_policy(obs_dim: int, act_dim: int):
    weights = np.random.default_rng(0).normal(scale=0.3, size=(obs_dim, act_dim)).astype(np.float32)
    # Outputs beyond [-1, 1] exercise the clipping; episodes end at different times (HalfCheetah flips over).
    return lambda obs, idx: 1.2 * np.tanh(obs @ weights)


@pytest.mark.parametrize(
    "env_id, obs_dim, act_dim",
    [
        ("MO-HalfCheetah-v2", 17, 6),
        ("MO-Swimmer-v2", 8, 2),
        ("MO-Hopper-v2", 11, 3),
        ("MO-Walker2d-v2", 17, 6),
        ("MOSB-HalfCheetah-v5", 17, 6),
        ("MOSB-Hopper-v5", 11, 3),
        ("MOSB-Walker2d-v5", 17, 6),
        ("MO-Hopper-3obj-v5", 11, 3),
    ],
)
def test_backends_identical(env_id: str, obs_dim: int, act_dim: int) -> None:
    policy = _linear_policy(obs_dim, act_dim)
    seeds = [0, 1, 2, 7]
    gym_batch = run_episodes(env_id, policy, seeds, max_steps=120, record=True, backend="gymnasium")
    mj_batch = run_episodes(env_id, policy, seeds, max_steps=120, record=True, backend="mujoco")
    np.testing.assert_array_equal(mj_batch.returns, gym_batch.returns)
    np.testing.assert_array_equal(mj_batch.lengths, gym_batch.lengths)
    for mj_traj, gym_traj in zip(mj_batch.trajectories, gym_batch.trajectories, strict=True):
        assert mj_traj.keys() == gym_traj.keys()
        for key in gym_traj:
            np.testing.assert_array_equal(mj_traj[key], gym_traj[key], err_msg=key)


def test_halfcheetah_episodes_end_at_different_times() -> None:
    # The comparison above covers early termination only if some episodes do end early.
    batch = run_episodes("MO-HalfCheetah-v2", _linear_policy(17, 6), [0, 1, 2, 7], max_steps=120, backend="mujoco")
    assert batch.lengths.min() < 120 and len(set(batch.lengths.tolist())) > 1
