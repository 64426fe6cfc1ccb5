"""PEDA's D4MORL pickle format: a list of trajectory dicts.

Each trajectory holds ``observations`` (T, obs_dim), ``next_observations``, ``actions`` (T, act_dim),
``raw_rewards`` (T, n_objectives), ``preference`` (T, n_objectives, one row repeated) and ``terminals`` (T,).

**Time limits.** The original files were written under gym 0.21, whose ``TimeLimit`` wrapper reported the
500-step cut as ``done``, so their ``terminals`` is also true at the time limit. A trajectory whose last step
has ``terminals = True`` and whose length equals the environment's episode limit is therefore read as a
*timeout* (bootstrapping goes on), not a terminal. A genuine termination on exactly the last allowed step is
indistinguishable in those files and is read as a timeout too. Files written by :func:`save_d4morl` also
carry an explicit ``timeouts`` key (PEDA ignores unknown keys), which the loader then trusts instead.
"""

from __future__ import annotations

import os
import pickle
import re
from pathlib import Path
from typing import Any

import numpy as np

from sb3_prmorl._io import atomic_path
from sb3_prmorl.data.dataset import DatasetError, MODataset
from sb3_prmorl.safe_pickle import UnsafePickleError, load_pickle

__all__ = ["D4MORL_MAX_EPISODE_STEPS", "env_id_from_d4morl_name", "load_d4morl", "save_d4morl"]

#: Episode limit of every D4MORL environment.
D4MORL_MAX_EPISODE_STEPS = 500

_REQUIRED = ("observations", "next_observations", "actions", "terminals")


def env_id_from_d4morl_name(path: str | os.PathLike[str]) -> str | None:
    """
    The env id in a D4MORL file name such as ``MO-HalfCheetah-v2_50000_amateur_uniform.pkl``, else ``None``.

    :param path: the file
    """
    match = re.match(r"(MO-[A-Za-z0-9]+-v\d+)", Path(path).name)
    return match.group(1) if match else None


def load_d4morl(
    path: str | os.PathLike[str],
    env_id: str | None = None,
    max_episode_steps: int = D4MORL_MAX_EPISODE_STEPS,
    n_objectives: int | None = None,
) -> MODataset:
    """
    Read a D4MORL pickle through the restricted unpickler (numpy arrays and builtin containers only).

    :param path: the ``.pkl`` file
    :param env_id: the environment; ``None`` reads it from a D4MORL-style file name
    :param max_episode_steps: the episode limit; a trajectory of this length whose last step is marked
        terminal is read as a timeout (see the module docstring)
    :param n_objectives: the number of objectives expected (the environment's), if known
    :raises DatasetError: naming the file, the trajectory, the key and the problem
    :raises UnsafePickleError: naming the file and a global outside the allow-list (a ``ValueError`` too)
    """
    source = os.fspath(path)
    if os.path.isdir(path):
        raise DatasetError(f"{source}: is a directory, not a D4MORL pickle")
    if not os.path.exists(path):
        raise DatasetError(f"{source}: no such file")
    try:
        data = load_pickle(path)
    except UnsafePickleError:
        raise
    except pickle.UnpicklingError as error:  # truncated or not a pickle at all
        raise DatasetError(str(error)) from error
    if isinstance(data, dict) and "trajectories" in data:
        data = data["trajectories"]
    if not isinstance(data, list | tuple):
        raise DatasetError(f"{source}: expected a list of trajectory dicts, got {type(data).__name__}")
    trajectories = []
    for index, trajectory in enumerate(data):
        if not isinstance(trajectory, dict):
            raise DatasetError(f"{source}: trajectory {index} is a {type(trajectory).__name__}, not a dict")
        trajectories.append(_from_peda(trajectory, index, source, max_episode_steps))
    env_id = env_id or env_id_from_d4morl_name(path)
    dataset = MODataset.from_trajectories(
        trajectories,
        env_id=env_id,
        source=source,
        metadata={"source_format": "d4morl", "source_file": Path(path).name, "max_episode_steps": max_episode_steps},
    )
    dataset.validate(source, n_objectives=n_objectives)
    return dataset


def _from_peda(trajectory: dict[str, Any], index: int, source: str, max_episode_steps: int) -> dict[str, np.ndarray]:
    for key in _REQUIRED:
        if key not in trajectory:
            raise DatasetError(f"{source}: trajectory {index} has no key '{key}'")

    def array(key: str) -> np.ndarray:
        value = np.asarray(trajectory[key])
        if value.ndim == 0 or value.dtype.kind not in "biuf":
            raise DatasetError(
                f"{source}: trajectory {index}: '{key}' must be a numeric array with one row per step, got "
                f"{type(trajectory[key]).__name__} of dtype {value.dtype} and shape {value.shape}"
            )
        return value

    if "raw_rewards" in trajectory:
        rewards = array("raw_rewards")
    elif "rewards" in trajectory and np.ndim(trajectory["rewards"]) == 2:
        rewards = array("rewards")
    else:
        raise DatasetError(f"{source}: trajectory {index} has no key 'raw_rewards' (the vector rewards)")
    observations = array("observations")
    length = len(observations)
    terminals = array("terminals").astype(bool).reshape(-1).copy()
    if len(terminals) != length:
        raise DatasetError(
            f"{source}: trajectory {index}: 'terminals' has {len(terminals)} steps, 'observations' has {length}"
        )
    if "timeouts" in trajectory:
        timeouts = array("timeouts").astype(bool).reshape(-1).copy()
        if len(timeouts) != length:
            raise DatasetError(
                f"{source}: trajectory {index}: 'timeouts' has {len(timeouts)} steps, 'observations' has {length}"
            )
        # save_d4morl marks time-limit ends in both keys, as PEDA's files do; the explicit key wins.
        terminals &= ~timeouts
    else:
        timeouts = np.zeros(length, dtype=bool)
        if length == max_episode_steps and length > 0 and terminals[-1]:
            # gym 0.21's TimeLimit marked the cut as done (see the module docstring).
            terminals[-1], timeouts[-1] = False, True
    converted = {
        "observations": observations,
        "next_observations": array("next_observations"),
        "actions": array("actions"),
        "rewards": rewards,
        "terminals": terminals,
        "timeouts": timeouts,
    }
    if "preference" in trajectory:
        converted["preference"] = array("preference")
    return converted


def save_d4morl(
    dataset: MODataset,
    path: str | os.PathLike[str],
    timeouts_as_terminals: bool = True,
    protocol: int = 4,
) -> Path:
    """
    Write a dataset as a D4MORL pickle (for PEDA, or a round trip), atomically.

    Each trajectory gets ``preference`` (its behaviour preference where known, else the estimate
    ``R / ||R||_1``), repeated per step as in D4MORL, and an extra ``timeouts`` key.

    :param dataset: the dataset
    :param path: the ``.pkl`` file to write
    :param timeouts_as_terminals: also set ``terminals`` at time-limit ends, as PEDA's files do
    :param protocol: the pickle protocol (4 is readable by every Python 3 that PEDA runs on)
    :return: the path written
    """
    dataset.validate(source=f"dataset to write to {os.fspath(path)}")
    preferences = (
        dataset.behaviour_preferences
        if dataset.behaviour_preferences is not None
        else dataset.estimated_preferences().astype(np.float32)
    )
    trajectories = []
    for index, (start, length) in enumerate(zip(dataset.trajectory_starts, dataset.trajectory_lengths, strict=True)):
        rows = slice(int(start), int(start + length))
        terminals = dataset.terminals[rows] | (dataset.timeouts[rows] if timeouts_as_terminals else False)
        trajectories.append(
            {
                "observations": dataset.observations[rows],
                "next_observations": dataset.next_observations[rows],
                "actions": dataset.actions[rows],
                "raw_rewards": dataset.rewards[rows],
                "preference": np.repeat(preferences[index : index + 1], int(length), axis=0),
                "terminals": terminals,
                "timeouts": dataset.timeouts[rows],
            }
        )
    with atomic_path(path) as temporary, open(temporary, "wb") as file:
        pickle.dump(trajectories, file, protocol=protocol)
    return Path(path)
