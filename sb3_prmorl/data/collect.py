"""Collecting new datasets: D4MORL-style from PGMORL policies, MOSB-style from a single-preference SAC agent."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numpy as np

from sb3_prmorl.data.dataset import MODataset
from sb3_prmorl.data.pgmorl import PGMORLPolicySet, load_pgmorl_policies
from sb3_prmorl.envs import make_env
from sb3_prmorl.rollout import run_episodes
from sb3_prmorl.version import __version__

__all__ = [
    "AMATEUR_DETERMINISTIC_PROBABILITY",
    "AMATEUR_SCALE_RANGE",
    "amateur_policy",
    "collect_d4morl",
    "expert_policy",
    "sample_collectable_preferences",
]

#: PEDA's amateur recipe: the probability of the deterministic action at a step...
AMATEUR_DETERMINISTIC_PROBABILITY = 0.35
#: ...and otherwise the range of the scalar the deterministic action is multiplied by.
AMATEUR_SCALE_RANGE = (0.35, 1.65)

Policy = Callable[[np.ndarray, np.ndarray], np.ndarray]


def sample_collectable_preferences(
    normalised_objectives: np.ndarray, n: int, rng: np.random.Generator, max_rounds: int = 10_000
) -> np.ndarray:
    """
    PEDA's "uniform" preferences: flat-Dirichlet draws ``k / k.sum()`` with ``k ~ Exponential(1)``, rejected
    unless every component lies within the range the policies' normalised objectives span.

    :param normalised_objectives: ``objs / objs.sum(axis=1)``, shape ``(n_policies, n_objectives)``
    :param n: how many preferences
    :param rng: the random generator
    :param max_rounds: a bound on rejection rounds
    :return: shape ``(n, n_objectives)``
    """
    low, high = normalised_objectives.min(axis=0), normalised_objectives.max(axis=0)
    accepted: list[np.ndarray] = []
    count = 0
    for _ in range(max_rounds):
        # Draw in blocks, keep the accepted rows in draw order (the same as one-at-a-time rejection).
        draws = rng.exponential(1.0, size=(max(2 * (n - count), 16), normalised_objectives.shape[1]))
        draws /= draws.sum(axis=1, keepdims=True)
        keep = draws[np.all((draws >= low) & (draws <= high), axis=1)]
        accepted.append(keep)
        count += len(keep)
        if count >= n:
            return np.concatenate(accepted)[:n]
    raise RuntimeError(f"could not draw {n} preferences within [{low}, {high}] in {max_rounds} rounds")


def expert_policy(policies: PGMORLPolicySet, policy_of_episode: np.ndarray) -> Policy:
    """
    The expert behaviour: every step the deterministic action of the episode's PGMORL policy.

    :param policies: the PGMORL policies
    :param policy_of_episode: the policy index of each episode, shape ``(n_episodes,)``
    """

    def act(observations: np.ndarray, episodes: np.ndarray) -> np.ndarray:
        return policies.act(observations, policy_of_episode[episodes])

    return act


def amateur_policy(
    policies: PGMORLPolicySet,
    policy_of_episode: np.ndarray,
    rng: np.random.Generator,
    random_action_branch: bool = False,
    deterministic_probability: float = AMATEUR_DETERMINISTIC_PROBABILITY,
    scale_range: tuple[float, float] = AMATEUR_SCALE_RANGE,
) -> Policy:
    """
    PEDA's amateur behaviour: per step, with probability ``deterministic_probability`` the deterministic action
    (a uniformly random action instead where ``random_action_branch``, PEDA's Swimmer), else the deterministic
    action times one scalar drawn from ``U(scale_range)``; then clipped to [-1, 1].

    :param policies: the PGMORL policies
    :param policy_of_episode: the policy index of each episode, shape ``(n_episodes,)``
    :param rng: the random generator of the noise
    :param random_action_branch: replace the deterministic branch by a uniform random action
    :param deterministic_probability: probability of the first branch
    :param scale_range: range of the multiplier of the second branch
    """

    def act(observations: np.ndarray, episodes: np.ndarray) -> np.ndarray:
        actions = policies.act(observations, policy_of_episode[episodes])
        first_branch = rng.random(len(actions)) < deterministic_probability
        scales = rng.uniform(*scale_range, size=(len(actions), 1))
        noisy = actions * scales
        if random_action_branch:
            random_actions = rng.uniform(-1.0, 1.0, size=actions.shape)
            noisy = np.where(first_branch[:, None], random_actions, noisy)
        else:
            noisy = np.where(first_branch[:, None], actions, noisy)
        return np.clip(noisy, -1.0, 1.0)

    return act


def collect_d4morl(
    env_id: str,
    pgmorl_dir: str | os.PathLike[str],
    n_trajectories: int,
    quality: Literal["expert", "amateur"] = "expert",
    preferences: Literal["uniform"] | np.ndarray = "uniform",
    seed: int = 0,
    progress_bar: bool = False,
    max_steps: int | None = None,
    backend: str = "auto",
) -> MODataset:
    """
    Collect a D4MORL-style dataset with PGMORL's Pareto-set policies, following PEDA's recipe
    (``data_generation/collect_env_new.py``): a preference per trajectory (PEDA's "uniform": rejection-sampled
    flat Dirichlet within the range of the policies' normalised objectives), the policy nearest to it, a reset
    with the trajectory's own seed, then the expert (deterministic) or amateur (noisy) behaviour to the end of
    the episode. All trajectories run as one batch through :func:`sb3_prmorl.rollout.run_episodes`.

    :param env_id: the vector-reward env, e.g. ``"MO-HalfCheetah-v2"``
    :param pgmorl_dir: the folder of the env's PGMORL policies
    :param n_trajectories: how many trajectories
    :param quality: ``"expert"`` or ``"amateur"``
    :param preferences: ``"uniform"``, or an explicit array ``(n_trajectories, n_objectives)``
    :param seed: seeds the preferences, the per-trajectory reset seeds and the amateur noise
    :param progress_bar: show a progress bar over the time steps
    :param max_steps: the episode limit; ``None`` keeps the env's (500 for the D4MORL envs)
    :param backend: the stepping backend of :func:`~sb3_prmorl.rollout.run_episodes`
    :return: the dataset, with each trajectory's behaviour preference and the provenance in ``metadata``
    """
    if quality not in ("expert", "amateur"):
        raise ValueError(f"quality must be 'expert' or 'amateur', got {quality!r}")
    if n_trajectories < 1:
        raise ValueError(f"n_trajectories must be >= 1, got {n_trajectories}")
    policies = load_pgmorl_policies(pgmorl_dir)
    env = make_env(env_id)
    obs_shape, act_shape = env.observation_space.shape, env.action_space.shape
    env.close()
    if obs_shape != (policies.obs_dim,) or act_shape != (policies.act_dim,):
        raise ValueError(
            f"the policies of {pgmorl_dir} take {policies.obs_dim} observations and give {policies.act_dim} actions, "
            f"but {env_id} has observation shape {obs_shape} and action shape {act_shape}: wrong folder?"
        )
    preference_rng, seed_rng, noise_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
    if isinstance(preferences, str):
        if preferences != "uniform":
            raise ValueError(f"preferences must be 'uniform' or an array, got {preferences!r}")
        behaviour = sample_collectable_preferences(policies.normalised_objectives(), n_trajectories, preference_rng)
    else:
        behaviour = np.asarray(preferences, dtype=np.float64)
        if behaviour.shape != (n_trajectories, policies.n_objectives):
            raise ValueError(
                f"preferences must have shape ({n_trajectories}, {policies.n_objectives}), got {behaviour.shape}"
            )
    policy_of_episode = policies.nearest_policy(behaviour)
    env_seeds = seed_rng.integers(0, 2**31 - 1, size=n_trajectories)
    if quality == "expert":
        policy = expert_policy(policies, policy_of_episode)
    else:
        # PEDA's Swimmer replaces the deterministic branch by a random action.
        policy = amateur_policy(
            policies, policy_of_episode, noise_rng, random_action_branch="swimmer" in env_id.lower()
        )

    started = time.time()
    batch = run_episodes(
        env_id,
        policy,
        seeds=env_seeds.tolist(),
        max_steps=max_steps,
        record=True,
        backend=backend,
        progress_bar=progress_bar,
    )
    assert batch.trajectories is not None
    trajectories = [dict(t, preference=behaviour[i : i + 1]) for i, t in enumerate(batch.trajectories)]
    metadata: dict[str, Any] = {
        "collector": "sb3_prmorl.data.collect.collect_d4morl",
        "recipe": "PEDA data_generation/collect_env_new.py (D4MORL)",
        "env_id": env_id,
        "quality": quality,
        "preferences": preferences if isinstance(preferences, str) else "given",
        "seed": seed,
        "n_trajectories": n_trajectories,
        "max_steps": max_steps,
        "pgmorl_dir": Path(pgmorl_dir).name,
        "pgmorl_n_policies": policies.n_policies,
        "policy_indices": policy_of_episode.tolist(),
        "env_seeds": env_seeds.tolist(),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "collection_seconds": round(time.time() - started, 2),
        "library_version": __version__,
    }
    return MODataset.from_trajectories(
        trajectories, env_id=env_id, source=f"collect_d4morl({env_id})", metadata=metadata
    )
