"""D4RL-style HDF5 files, turned into two-objective MOSB datasets (or read with their stored vector rewards).

A D4RL MuJoCo file holds flat arrays ``observations``, ``actions``, ``rewards`` (scalar), ``terminals``,
``timeouts``, ``infos/qpos`` and ``infos/qvel`` (the simulator state *at* each observation) and sometimes
``next_observations``. MOSB (the paper's Appendix D) keeps states and actions and replaces the reward by two
objectives, running fast and saving energy::

    r = [vx + 1, 5 - sum(a ** 2)]

**Forward velocity.** Gymnasium's MuJoCo envs report ``info["x_velocity"] = (x_after - x_before) / dt``,
the root's x position ``qpos[0]`` differenced over one environment step (``dt = frame_skip * timestep``).
That is the average velocity over the step's physics sub-steps, not ``qvel[0]`` (the velocity at its end),
so this module differences ``infos/qpos[:, 0]``: ``vx_t = (qpos_{t+1}[0] - qpos_t[0]) / dt`` within a
trajectory. The last step of a trajectory has no next state in a D4RL file; files written by
:func:`save_d4rl` carry ``infos/next_qpos`` for every step and need no approximation, while for the others
the last step falls back to ``qvel[0]`` of its own state, and the metadata count those steps.

**Stored objectives.** Files written by :func:`sb3_prmorl.data.mosb.collect_mosb` also hold the env's own vector
reward as ``infos/objectives``. A file whose stored objectives are not two (``MO-Hopper-3obj-v5``'s run, jump
and energy) is read with them as its rewards, since the MOSB recomputation knows two objectives only;
``objectives="stored"`` asks for them on any file that has them.

Trajectories are cut after each step with ``terminals`` or ``timeouts`` set; a trailing unfinished piece is
read as a timeout. Without ``next_observations`` the next observation is the following row; the final row
of a timed-out trajectory then has none and is dropped (as ``d4rl.qlearning_dataset`` does), and a
terminal row keeps its own observation (it is never bootstrapped from).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Literal

import h5py
import numpy as np

from sb3_prmorl._io import atomic_path
from sb3_prmorl.data.dataset import DatasetError, MODataset
from sb3_prmorl.data.hdf5 import attr_text, compression_options, metadata_to_json, open_hdf5, read_array
from sb3_prmorl.envs.mujoco_mo import mosb_objectives

__all__ = [
    "D4RL_KEYS",
    "ENV_DT",
    "env_dt",
    "load_d4rl",
    "mosb_objectives",
    "save_d4rl",
    "x_velocity_from_qpos",
]

#: The flat arrays every D4RL-style file must hold.
D4RL_KEYS = ("observations", "actions", "rewards", "terminals", "timeouts", "infos/qpos", "infos/qvel")

#: Environment step length ``frame_skip * timestep`` of the Gymnasium MuJoCo bodies, by lower-case name.
ENV_DT = {"halfcheetah": 0.05, "hopper": 0.008, "walker2d": 0.008, "ant": 0.05, "swimmer": 0.04}


def env_dt(env_id: str) -> float:
    """
    The step length of a MuJoCo env id (``MO-HalfCheetah-v2``, ``halfcheetah-medium-v2``, ``Hopper-v5``, ...).

    :param env_id: an id naming one of the bodies in :data:`ENV_DT`
    :raises ValueError: when the id names none of them
    """
    name = env_id.lower().replace("_", "").replace("-", "")
    for body, dt in ENV_DT.items():
        if body in name:
            return dt
    raise ValueError(f"cannot tell the step length dt of env {env_id!r}; pass dt explicitly")


def x_velocity_from_qpos(
    qpos: np.ndarray,
    qvel: np.ndarray,
    trajectory_lengths: np.ndarray,
    dt: float,
    next_qpos: np.ndarray | None = None,
) -> tuple[np.ndarray, int]:
    """
    Gymnasium's ``x_velocity`` per step, from root x positions differenced over ``dt``.

    :param qpos: state positions at each observation, shape ``(N, nq)``
    :param qvel: state velocities at each observation, shape ``(N, nv)`` (the fallback at trajectory ends)
    :param trajectory_lengths: lengths of the back-to-back trajectories, summing to ``N``
    :param dt: the environment step length
    :param next_qpos: positions after each step, shape ``(N, nq)``, if stored (then exact everywhere)
    :return: the velocities, shape ``(N,)``, and how many steps used the ``qvel[0]`` fallback
    """
    x = np.asarray(qpos, dtype=np.float64)[:, 0]
    if next_qpos is not None:
        return (np.asarray(next_qpos, dtype=np.float64)[:, 0] - x) / dt, 0
    next_x = np.empty_like(x)
    next_x[:-1] = x[1:]
    velocity = (next_x - x) / dt
    last = np.cumsum(trajectory_lengths) - 1
    velocity[last] = np.asarray(qvel, dtype=np.float64)[last, 0]
    return velocity, len(last)


def load_d4rl(
    path: str | os.PathLike[str],
    env_id: str | None = None,
    dt: float | None = None,
    speed_offset: float = 1.0,
    energy_offset: float = 5.0,
    objectives: Literal["mosb", "stored"] | None = None,
) -> MODataset:
    """
    Read a D4RL-style HDF5 file as a two-objective MOSB dataset, or with its stored vector rewards (see the module
    docstring).

    :param path: the file
    :param env_id: the Gymnasium id the data belong to (also the source of ``dt`` when not given); ``None``
        takes the file's ``env_id`` attribute where there is one
    :param dt: the environment step length; ``None`` infers it from the env id, else from the file name
    :param speed_offset: see :func:`mosb_objectives`
    :param energy_offset: see :func:`mosb_objectives`
    :param objectives: ``"mosb"`` recomputes the two MOSB objectives, ``"stored"`` reads ``infos/objectives``;
        ``None``: stored where the file stores other than two objectives, else recomputed
    :raises DatasetError: naming the file, the key and the problem
    """
    source = os.fspath(path)
    with open_hdf5(path) as file:
        for key in D4RL_KEYS:
            if key not in file:
                raise DatasetError(f"{source}: missing key '{key}' (a D4RL-style file holds {', '.join(D4RL_KEYS)})")
        arrays = {
            key: read_array(file, key, source)
            for key in (*D4RL_KEYS, "next_observations", "infos/next_qpos", "infos/objectives")
            if key in file
        }
        attrs = {key: attr_text(value) for key, value in file.attrs.items()}
    env_id = env_id or attrs.get("env_id") or None
    if dt is None:
        # D4RL's own files record no env, but their names do ("halfcheetah-medium-v2.hdf5").
        try:
            dt = env_dt(env_id or Path(path).name)
        except ValueError as error:
            raise DatasetError(f"{source}: cannot tell the env's step length dt; pass env_id or dt") from error

    n = len(arrays["observations"])
    for key, array in arrays.items():
        if len(array) != n:
            raise DatasetError(
                f"{source}: '{key}' has {len(array)} rows but 'observations' has {n} (mismatched lengths)"
            )
    if n == 0:
        raise DatasetError(f"{source}: the dataset is empty (no transitions)")
    terminals = arrays["terminals"].astype(bool).reshape(-1)
    timeouts = arrays["timeouts"].astype(bool).reshape(-1) & ~terminals
    unfinished = not (terminals[-1] or timeouts[-1])
    if unfinished:
        timeouts = timeouts.copy()
        timeouts[-1] = True
    ends = np.flatnonzero(terminals | timeouts)
    lengths = np.diff(np.concatenate(([-1], ends)))

    velocity, approximated = x_velocity_from_qpos(
        arrays["infos/qpos"], arrays["infos/qvel"], lengths, dt, arrays.get("infos/next_qpos")
    )
    actions = arrays["actions"]
    stored = arrays.get("infos/objectives")
    if objectives is None:
        objectives = "stored" if stored is not None and stored.reshape(n, -1).shape[1] != 2 else "mosb"
    if objectives == "stored":
        if stored is None:
            raise DatasetError(f"{source}: objectives='stored' but the file has no 'infos/objectives'")
        rewards = stored.reshape(n, -1).astype(np.float64)
        objective_names = [f"infos/objectives[:, {i}] (stored)" for i in range(rewards.shape[1])]
    elif objectives == "mosb":
        rewards = mosb_objectives(velocity, actions.reshape(n, -1), speed_offset, energy_offset)
        objective_names = [f"x_velocity + {speed_offset}", f"{energy_offset} - sum(action ** 2)"]
    else:
        raise ValueError(f"objectives must be 'mosb', 'stored' or None, got {objectives!r}")
    observations = arrays["observations"]
    keep = np.ones(n, dtype=bool)
    if "next_observations" in arrays:
        next_observations = arrays["next_observations"]
    else:
        next_observations = np.empty_like(observations)
        next_observations[:-1] = observations[1:]
        next_observations[ends] = observations[ends]
        # A timed-out last row has no next observation in the file: drop it, and its predecessor ends the piece.
        dropped = ends[timeouts[ends]]
        keep[dropped] = False
        shortened = dropped[(dropped > 0) & ~np.isin(dropped - 1, ends)]
        timeouts = timeouts.copy()
        timeouts[shortened - 1] = True
        lengths = np.bincount(np.repeat(np.arange(len(lengths)), lengths)[keep], minlength=len(lengths))
        lengths = lengths[lengths > 0]

    metadata: dict[str, Any] = {
        "source_format": "d4rl",
        "source_file": Path(path).name,
        "objectives": objective_names,
        "dt": dt,
        "x_velocity_from": "infos/next_qpos" if "infos/next_qpos" in arrays else "infos/qpos differences",
        "x_velocity_qvel_fallback_steps": approximated,
        "unfinished_last_trajectory_read_as_timeout": bool(unfinished),
    }
    if "metadata" in attrs:
        try:
            metadata["file_metadata"] = json.loads(attrs["metadata"])
        except json.JSONDecodeError:
            metadata["file_metadata"] = attrs["metadata"]
    dataset = MODataset(
        observations=observations[keep],
        actions=actions[keep],
        rewards=rewards[keep],
        next_observations=next_observations[keep],
        terminals=terminals[keep],
        timeouts=timeouts[keep],
        trajectory_lengths=lengths,
        env_id=env_id,
        metadata=metadata,
    )
    dataset.validate(source, n_objectives=rewards.shape[1])
    return dataset


def save_d4rl(
    path: str | os.PathLike[str],
    observations: np.ndarray,
    actions: np.ndarray,
    rewards: np.ndarray,
    terminals: np.ndarray,
    timeouts: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    next_observations: np.ndarray | None = None,
    next_qpos: np.ndarray | None = None,
    env_id: str | None = None,
    metadata: dict[str, Any] | None = None,
    compression: str | None = "gzip",
    extra: dict[str, np.ndarray] | None = None,
) -> Path:
    """
    Write flat arrays in the D4RL layout, atomically (a temporary file, then a rename).

    :param path: the ``.hdf5`` file to write
    :param observations: shape ``(N, obs_dim)``
    :param actions: shape ``(N, act_dim)``
    :param rewards: the scalar reward, shape ``(N,)``
    :param terminals: true terminal states, shape ``(N,)``
    :param timeouts: time-limit ends, shape ``(N,)``
    :param qpos: simulator positions at each observation, shape ``(N, nq)`` (``infos/qpos``)
    :param qvel: simulator velocities at each observation, shape ``(N, nv)`` (``infos/qvel``)
    :param next_observations: shape ``(N, obs_dim)``, optional
    :param next_qpos: positions after each step, shape ``(N, nq)``, optional (``infos/next_qpos``, an extension
        that makes the forward velocity exact at trajectory ends)
    :param env_id: stored as the ``env_id`` attribute
    :param metadata: provenance, stored as JSON in the ``metadata`` attribute
    :param compression: ``"gzip"``, ``"lzf"`` or ``None``
    :param extra: further arrays of ``N`` rows by key (e.g. ``"infos/objectives"``), written as they are
    :return: the path written
    """
    arrays: dict[str, np.ndarray] = {
        "observations": np.asarray(observations, dtype=np.float32),
        "actions": np.asarray(actions, dtype=np.float32),
        "rewards": np.asarray(rewards, dtype=np.float32).reshape(-1),
        "terminals": np.asarray(terminals, dtype=bool).reshape(-1),
        "timeouts": np.asarray(timeouts, dtype=bool).reshape(-1),
        "infos/qpos": np.asarray(qpos, dtype=np.float64),
        "infos/qvel": np.asarray(qvel, dtype=np.float64),
    }
    if next_observations is not None:
        arrays["next_observations"] = np.asarray(next_observations, dtype=np.float32)
    if next_qpos is not None:
        arrays["infos/next_qpos"] = np.asarray(next_qpos, dtype=np.float64)
    arrays.update({key: np.asarray(value) for key, value in (extra or {}).items()})
    n = len(arrays["observations"])
    for key, array in arrays.items():
        if len(array) != n:
            raise ValueError(f"'{key}' has {len(array)} rows but 'observations' has {n}")
    options = compression_options(compression)
    with atomic_path(path) as temporary, h5py.File(temporary, "w") as file:
        if env_id is not None:
            file.attrs["env_id"] = env_id
        file.attrs["metadata"] = metadata_to_json(metadata or {})
        for key, array in arrays.items():
            file.create_dataset(key, data=array, **options)
    return Path(path)
