"""Small random datasets and an equality check, shared by the data-format tests."""

from __future__ import annotations

import os
import pickle
import sys
import types
from pathlib import Path

import numpy as np
import torch as th

from sb3_prmorl.data import MODataset

#: The PGMORL behaviour policies, where this checkout has them: ``$SB3_PRMORL_PGMORL`` or ``../shared/pgmorl``
#: beside the repository. Tests that need them skip elsewhere.
PGMORL_ROOT = Path(os.environ.get("SB3_PRMORL_PGMORL", Path(__file__).resolve().parents[2] / "shared" / "pgmorl"))


def random_dataset(
    lengths: tuple[int, ...] = (5, 3, 7),
    obs_dim: int = 3,
    act_dim: int = 2,
    n_objectives: int = 2,
    seed: int = 0,
    with_preferences: bool = True,
    ends: tuple[str, ...] | None = None,
) -> MODataset:
    """
    A valid dataset of random numbers; ``ends[i]`` is ``"terminal"``, ``"timeout"`` or ``"none"`` for
    trajectory i (default: alternate terminal and timeout).
    """
    rng = np.random.default_rng(seed)
    n = sum(lengths)
    ends = ends or tuple("terminal" if i % 2 == 0 else "timeout" for i in range(len(lengths)))
    terminals = np.zeros(n, dtype=bool)
    timeouts = np.zeros(n, dtype=bool)
    last = np.cumsum(lengths) - 1
    for end, row in zip(ends, last, strict=True):
        terminals[row] = end == "terminal"
        timeouts[row] = end == "timeout"
    preferences = rng.dirichlet(np.ones(n_objectives), size=len(lengths)) if with_preferences else None
    return MODataset(
        observations=rng.normal(size=(n, obs_dim)),
        actions=rng.uniform(-1, 1, size=(n, act_dim)),
        rewards=rng.uniform(0, 2, size=(n, n_objectives)),
        next_observations=rng.normal(size=(n, obs_dim)),
        terminals=terminals,
        timeouts=timeouts,
        trajectory_lengths=np.array(lengths),
        behaviour_preferences=preferences,
        env_id="MO-Toy-v0",
        metadata={"made_by": "random_dataset", "seed": seed},
    )


def fall_then_cut_dataset() -> MODataset:
    """A 3-step trajectory that ends in a fall, then a 4-step one cut by the time limit; reward t + 1, 10 (t + 1)."""
    n = 7
    steps = np.arange(n, dtype=np.float64)
    terminals, timeouts = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    terminals[2], timeouts[6] = True, True
    return MODataset(
        observations=np.stack((steps, -steps), axis=1),
        actions=np.linspace(-0.9, 0.9, n)[:, None],
        rewards=np.stack((steps + 1, 10 * (steps + 1)), axis=1),
        next_observations=np.stack((steps + 0.5, -steps - 0.5), axis=1),
        terminals=terminals,
        timeouts=timeouts,
        trajectory_lengths=np.array([3, 4]),
    )


def assert_same_data(a: MODataset, b: MODataset) -> None:
    """The arrays of two datasets are equal (metadata and env id not compared)."""
    for key in ("observations", "actions", "rewards", "next_observations", "terminals", "timeouts"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    np.testing.assert_array_equal(a.trajectory_lengths, b.trajectory_lengths)
    np.testing.assert_array_equal(a.action_low, b.action_low)
    np.testing.assert_array_equal(a.action_high, b.action_high)
    if a.behaviour_preferences is None:
        assert b.behaviour_preferences is None
    else:
        np.testing.assert_array_equal(a.behaviour_preferences, b.behaviour_preferences)


def write_running_mean_std_pickle(path: Path, stats: dict[str, tuple[np.ndarray, np.ndarray, float]]) -> Path:
    """
    Write ``{key: RunningMeanStd(mean, var, count)}`` the way PGMORL did: objects of the class
    ``baselines.common.running_mean_std.RunningMeanStd`` (faked in ``sys.modules`` while pickling).
    """
    module = types.ModuleType("baselines.common.running_mean_std")

    class RunningMeanStdOriginal:
        pass

    RunningMeanStdOriginal.__module__ = module.__name__
    RunningMeanStdOriginal.__qualname__ = RunningMeanStdOriginal.__name__ = "RunningMeanStd"
    module.RunningMeanStd = RunningMeanStdOriginal
    names = ["baselines", "baselines.common", "baselines.common.running_mean_std"]
    saved = {name: sys.modules.get(name) for name in names}
    try:
        for name in names[:-1]:
            sys.modules[name] = types.ModuleType(name)
        sys.modules[names[-1]] = module
        objects = {}
        for key, (mean, var, count) in stats.items():
            rms = RunningMeanStdOriginal()
            rms.mean, rms.var, rms.count = mean, var, count
            objects[key] = rms
        path.write_bytes(pickle.dumps(objects, protocol=3))
    finally:
        for name, value in saved.items():
            if value is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = value
    return path


def write_policy_folder(
    folder: Path, n_policies: int, obs_dim: int, act_dim: int, seed: int = 0, output_scale: float = 1.0
) -> list[dict]:
    """
    A PGMORL-style policy folder of random policies (``EP_policy_{i}.pt``, ``EP_env_params_{i}.pkl``,
    ``objs.txt``); returns each policy's state dict, observation mean and variance. ``output_scale``
    scales the last layer's weights (small values keep the actions inside the clip).
    """
    hidden = 64
    generator = th.Generator().manual_seed(seed)
    rng = np.random.default_rng(seed)
    folder.mkdir()
    policies = []
    for i in range(n_policies):
        state = {
            "base.actor.0.weight": th.randn(hidden, obs_dim, generator=generator, dtype=th.float64),
            "base.actor.0.bias": th.randn(hidden, generator=generator, dtype=th.float64),
            "base.actor.2.weight": th.randn(hidden, hidden, generator=generator, dtype=th.float64) / 8,
            "base.actor.2.bias": th.randn(hidden, generator=generator, dtype=th.float64),
            "dist.fc_mean.weight": th.randn(act_dim, hidden, generator=generator, dtype=th.float64) * output_scale,
            "dist.fc_mean.bias": th.randn(act_dim, generator=generator, dtype=th.float64) / 4,
            "dist.logstd._bias": th.zeros(act_dim, 1, dtype=th.float64),
        }
        th.save(state, folder / f"EP_policy_{i}.pt")
        mean, var = rng.normal(size=obs_dim), rng.uniform(0.5, 2.0, size=obs_dim)
        write_running_mean_std_pickle(
            folder / f"EP_env_params_{i}.pkl",
            {"ob_rms": (mean, var, 100.0), "ret_rms": (np.zeros(()), np.ones(()), 1.0)},
        )
        policies.append({"state": state, "mean": mean, "var": var})
    np.savetxt(folder / "objs.txt", rng.uniform(1, 10, size=(n_policies, 2)), delimiter=",", fmt="%.6f")
    return policies


def save_rollout_d4rl(
    path: Path,
    rows: dict[str, np.ndarray],
    env_id: str,
    with_next_observations: bool = True,
    with_next_qpos: bool = False,
) -> Path:
    """
    Write recorded env steps as a D4RL-style file: ``rows`` holds ``obs``, ``act``, ``rew``, ``term``, ``trunc``,
    ``qpos``, ``qvel``, ``next_obs`` and (for ``with_next_qpos``) ``nqpos``, one row per step.
    """
    from sb3_prmorl.data.d4rl import save_d4rl

    return save_d4rl(
        path,
        observations=rows["obs"],
        actions=rows["act"],
        rewards=rows["rew"],
        terminals=rows["term"],
        timeouts=rows["trunc"],
        qpos=rows["qpos"],
        qvel=rows["qvel"],
        next_observations=rows["next_obs"] if with_next_observations else None,
        next_qpos=rows["nqpos"] if with_next_qpos else None,
        env_id=env_id,
    )


def random_halfcheetah_d4rl(
    path: Path, n: int, episode_length: int, with_next_observations: bool = True, seed: int = 0
) -> Path:
    """
    A D4RL-style file of ``n`` random HalfCheetah-shaped steps (17 observations, 6 actions, 9 qpos and qvel) in
    episodes of ``episode_length`` steps that end at a time limit; ``path``'s name may tell the body, or not.
    """
    from sb3_prmorl.data.d4rl import save_d4rl

    rng = np.random.default_rng(seed)
    return save_d4rl(
        path,
        observations=rng.normal(size=(n, 17)),
        actions=rng.uniform(-1, 1, size=(n, 6)),
        rewards=rng.normal(size=n),
        terminals=np.zeros(n, bool),
        timeouts=np.arange(n) % episode_length == episode_length - 1,
        qpos=rng.normal(size=(n, 9)),
        qvel=rng.normal(size=(n, 9)),
        next_observations=rng.normal(size=(n, 17)) if with_next_observations else None,
    )
