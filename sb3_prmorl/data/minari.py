"""Minari datasets from the local store (an optional extra: ``pip install sb3-prmorl[minari]``).

Minari keeps, per episode, ``T + 1`` observations, ``T`` actions, rewards, terminations and truncations. The
rewards stay vectors here (a multi-objective Minari dataset stores ``(T, n_objectives)``). Nothing is
downloaded: only datasets already in the local store (``MINARI_DATASETS_PATH``) are read.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np
from gymnasium import spaces

from sb3_prmorl.data.dataset import DatasetError, MODataset

__all__ = ["import_minari", "load_minari", "save_minari"]


def import_minari() -> ModuleType:
    """
    Import Minari, which is an optional dependency.

    :raises ImportError: saying which extra to install
    """
    try:
        import minari
    except ImportError as error:
        raise ImportError(
            "Reading Minari datasets needs the optional dependency minari: pip install sb3-prmorl[minari]"
        ) from error
    return minari


def load_minari(dataset_id: str, env_id: str | None = None, n_objectives: int | None = None) -> MODataset:
    """
    Read a Minari dataset from the local store, keeping vector rewards.

    :param dataset_id: the Minari id, e.g. ``"mujoco/halfcheetah/medium-v0"``
    :param env_id: the Gymnasium id to record; ``None`` takes the dataset's ``env_spec``
    :param n_objectives: the number of objectives expected (the environment's), if known
    :raises DatasetError: naming the dataset and the problem (not in the local store, empty, bad shapes)
    """
    minari = import_minari()
    source = f"minari:{dataset_id}"
    local = minari.list_local_datasets()
    if dataset_id not in local:
        known = ", ".join(sorted(local)) or "none"
        raise DatasetError(
            f"{source}: not in the local Minari store (datasets there: {known}); this library does not download"
        )
    minari_dataset = minari.load_dataset(dataset_id, download=False)
    trajectories = []
    for episode in minari_dataset.iterate_episodes():
        observations = np.asarray(episode.observations)
        length = len(episode.actions)
        if len(observations) != length + 1:
            raise DatasetError(
                f"{source}: episode {episode.id} has {len(observations)} observations for {length} actions "
                f"(Minari stores one more observation than actions)"
            )
        rewards = np.asarray(episode.rewards, dtype=np.float64)
        if rewards.ndim == 1:
            rewards = rewards[:, None]
        trajectories.append(
            {
                "observations": observations[:-1],
                "next_observations": observations[1:],
                "actions": np.asarray(episode.actions).reshape(length, -1),
                "rewards": rewards,
                "terminals": np.asarray(episode.terminations, dtype=bool),
                # Only the last step of an episode can be its end; Minari may flag both there.
                "timeouts": np.asarray(episode.truncations, dtype=bool) & ~np.asarray(episode.terminations, bool),
            }
        )
    spec = minari_dataset.spec.env_spec
    action_space = minari_dataset.action_space
    bounds: dict[str, Any] = {}
    if isinstance(action_space, spaces.Box):
        bounds = {"action_low": action_space.low, "action_high": action_space.high}
    dataset = MODataset.from_trajectories(
        trajectories,
        env_id=env_id or (spec.id if spec is not None else None),
        source=source,
        metadata={"source_format": "minari", "minari_dataset_id": dataset_id},
        **bounds,
    )
    dataset.validate(source, n_objectives=n_objectives)
    return dataset


def save_minari(dataset: MODataset, dataset_id: str, env: Any = None, **kwargs: Any) -> Any:
    """
    Write a dataset into the local Minari store (vector rewards kept).

    :param dataset: the dataset
    :param dataset_id: the new Minari id, e.g. ``"prmorl/halfcheetah/amateur-v0"``
    :param env: passed to ``minari.create_dataset_from_buffers`` (an env id, env or spec); ``None`` takes
        the dataset's ``env_id``
    :param kwargs: further arguments of ``minari.create_dataset_from_buffers`` (``author``, ``description``...)
    :return: the new ``MinariDataset``
    """
    minari = import_minari()
    from minari.data_collector import EpisodeBuffer

    dataset.validate(source=f"dataset to write to minari:{dataset_id}")
    buffers = []
    for index, (start, length) in enumerate(zip(dataset.trajectory_starts, dataset.trajectory_lengths, strict=True)):
        rows = slice(int(start), int(start + length))
        observations = np.concatenate((dataset.observations[rows], dataset.next_observations[rows][-1:]))
        buffers.append(
            EpisodeBuffer(
                id=index,
                observations=observations,
                actions=dataset.actions[rows],
                rewards=list(dataset.rewards[rows]),
                terminations=dataset.terminals[rows].tolist(),
                truncations=dataset.timeouts[rows].tolist(),
            )
        )
    return minari.create_dataset_from_buffers(
        dataset_id,
        buffers,
        env=env if env is not None else dataset.env_id,
        observation_space=dataset.observation_space,
        action_space=dataset.action_space,
        **kwargs,
    )
