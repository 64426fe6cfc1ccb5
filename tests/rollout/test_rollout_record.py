"""Recorded trajectories are consistent with the returns, the action bounds and the episode ends."""

import gymnasium
import numpy as np

import sb3_prmorl.envs  # noqa: F401  (registers the ids)
from sb3_prmorl.rollout import run_episodes


def _wild_policy(obs: np.ndarray, idx: np.ndarray) -> np.ndarray:
    # Deterministic, and well outside [-1, 1].
    return 3.0 * np.sin(obs[:, :6] * 5.0 + idx[:, None])


def test_trajectories_consistent() -> None:
    seeds = [11, 12, 13]
    batch = run_episodes("MO-HalfCheetah-v2", _wild_policy, seeds, max_steps=40, record=True)
    assert len(batch.trajectories) == len(seeds)
    for i, traj in enumerate(batch.trajectories):
        length = batch.lengths[i]
        assert traj["observations"].shape == (length, 17) and traj["observations"].dtype == np.float32
        assert traj["rewards"].shape == (length, 2) and traj["rewards"].dtype == np.float32
        assert np.all(np.abs(traj["actions"]) <= 1.0)
        np.testing.assert_array_equal(traj["next_observations"][:-1], traj["observations"][1:])
        np.testing.assert_allclose(traj["rewards"].astype(np.float64).sum(axis=0), batch.returns[i], rtol=1e-10)
        # Only the last step can end the episode, as a terminal or as a time-limit end, not both.
        assert not traj["terminals"][:-1].any() and not traj["timeouts"][:-1].any()
        assert traj["terminals"][-1] != traj["timeouts"][-1]
        assert traj["timeouts"][-1] == (length == 40)
        # The first observation is the env's own reset observation for that seed.
        env = gymnasium.make("MO-HalfCheetah-v2")
        first, _ = env.reset(seed=seeds[i])
        np.testing.assert_array_equal(traj["observations"][0], first.astype(np.float32))


def test_same_seeds_same_returns() -> None:
    a = run_episodes("MO-Swimmer-v2", lambda o, i: np.cos(o[:, :2]), [3, 4], max_steps=30)
    b = run_episodes("MO-Swimmer-v2", lambda o, i: np.cos(o[:, :2]), [3, 4], max_steps=30)
    np.testing.assert_array_equal(a.returns, b.returns)
    assert not np.array_equal(a.returns[0], a.returns[1])
