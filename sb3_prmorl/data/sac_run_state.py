"""
The whole state of a Stable-Baselines3 SAC run on one recorded MuJoCo env, saved between two ``learn`` calls
and restored into a freshly built run, so that a collection cut off resumes where it stood and writes the same
data as one that never stopped.

SB3's own ``save`` pickles the agent's attributes and leaves out the replay buffer, the env and the random
generators. This keeps all of them in one ``torch.save`` file of tensors, numbers and strings, which
:func:`load_run_state` reads with ``weights_only=True``: opening it runs no code from the file.
"""

from __future__ import annotations

import json
import os
import random
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import torch

from sb3_prmorl._io import atomic_path, load_versioned_state

__all__ = ["RUN_STATE_FORMAT", "capture_run_state", "load_run_state", "restore_run_state", "save_run_state"]

#: The format's version, stored in the file; another version is refused.
RUN_STATE_FORMAT = 1

_PHYSICS = mujoco.mjtState.mjSTATE_INTEGRATION
_BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
_MONITOR_FIELDS = ("rewards", "needs_reset", "total_steps", "episode_returns", "episode_lengths", "episode_times")


def _tensor(array: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(array))


def _wrappers(model: Any) -> tuple[Any, Any, gym.wrappers.TimeLimit | None, Any]:
    """The run's Monitor, recorder, TimeLimit and MuJoCo env, found along the one env's wrapper chain."""
    monitor = model.env.envs[0]
    recorder, time_limit, env = monitor.env, None, monitor.env.env
    while isinstance(env, gym.Wrapper):
        if isinstance(env, gym.wrappers.TimeLimit):
            time_limit = env
        env = env.env
    return monitor, recorder, time_limit, env


def capture_run_state(model: Any, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """
    Everything that decides how a SAC run goes on: networks, optimizers, entropy coefficient, counters, the last
    observation, the filled part of the replay buffer, the env's simulator state, episode step count and seed
    stream, the recorder's transitions, and the global random generators of torch, numpy and Python.

    :param model: a ``stable_baselines3.SAC`` on one env wrapped as ``Monitor(ScalarRewardRecorder(...))``,
        between two ``learn`` calls
    :param extra: the caller's own state: a dict of tensors, numbers, strings and lists of them
    :return: a dict that :func:`save_run_state` writes
    """
    monitor, recorder, time_limit, env = _wrappers(model)
    buffer = model.replay_buffer
    if buffer.optimize_memory_usage or buffer.n_envs != 1:
        raise ValueError("run states cover one env and a replay buffer without optimize_memory_usage")
    filled = buffer.buffer_size if buffer.full else buffer.pos
    physics = np.empty(mujoco.mj_stateSize(env.model, _PHYSICS))
    mujoco.mj_getState(env.model, env.data, physics, _PHYSICS)
    numpy_state = np.random.get_state()
    scalars = {
        "num_timesteps": model.num_timesteps,
        "n_updates": model._n_updates,
        "episode_num": model._episode_num,
        "progress_remaining": model._current_progress_remaining,
        "buffer_pos": buffer.pos,
        "buffer_full": buffer.full,
        "monitor": {name: getattr(monitor, name) for name in _MONITOR_FIELDS},
        "elapsed_steps": time_limit._elapsed_steps if time_limit is not None else None,
        "recording": recorder.recording,
        "env_rng": env.np_random.bit_generator.state,
        "action_space_rng": model.action_space.np_random.bit_generator.state,
        "numpy_rng": [numpy_state[0], *numpy_state[2:]],
        "python_rng": random.getstate(),
    }
    return {
        "format": RUN_STATE_FORMAT,
        "scalars": json.dumps(scalars),
        "policy": model.policy.state_dict(),
        "actor_optimizer": model.actor.optimizer.state_dict(),
        "critic_optimizer": model.critic.optimizer.state_dict(),
        "log_ent_coef": model.log_ent_coef.detach().clone() if model.ent_coef_optimizer is not None else None,
        "ent_coef_optimizer": model.ent_coef_optimizer.state_dict() if model.ent_coef_optimizer is not None else None,
        "last_obs": _tensor(model._last_obs),
        "last_episode_starts": _tensor(model._last_episode_starts),
        "buffer": {name: _tensor(getattr(buffer, name)[:filled]) for name in _BUFFER_ARRAYS},
        "recorder": {key: _tensor(np.stack(rows)) for key, rows in recorder.rows.items()},
        "recorder_observation": _tensor(recorder._observation),
        "physics": _tensor(physics),
        "numpy_rng_key": _tensor(numpy_state[1].astype(np.int64)),
        "torch_rng": torch.get_rng_state(),
        "extra": extra or {},
    }


def save_run_state(path: str | os.PathLike[str], state: dict[str, Any]) -> Path:
    """
    Write a state from :func:`capture_run_state` in one atomic replace: a run cut off while saving keeps its
    previous state.

    :param path: the file to write
    :param state: what :func:`capture_run_state` returned
    :return: the path written
    """
    with atomic_path(path) as tmp:
        torch.save(state, tmp)
    return Path(path)


def load_run_state(path: str | os.PathLike[str]) -> dict[str, Any]:
    """
    Read a state written by :func:`save_run_state`, with torch's restricted unpickler.

    :param path: the file
    :raises ValueError: for a file that is no run state, or one of another format version
    """
    return load_versioned_state(path, "SAC run state", RUN_STATE_FORMAT)


def restore_run_state(model: Any, state: dict[str, Any]) -> dict[str, Any]:
    """
    Put a captured state into a run built the same way (same env id and kwargs, same SAC arguments) that has not
    trained yet; its next ``learn(..., reset_num_timesteps=False)`` goes on as the saved run would have.

    :param model: the fresh ``stable_baselines3.SAC``
    :param state: what :func:`load_run_state` returned
    :return: the caller's ``extra`` state
    """
    scalars = json.loads(state["scalars"])
    monitor, recorder, time_limit, env = _wrappers(model)
    # A fresh Monitor refuses to step before a reset; the reset's effects are then overwritten.
    model.env.reset()
    model.policy.load_state_dict(state["policy"])
    model.actor.optimizer.load_state_dict(state["actor_optimizer"])
    model.critic.optimizer.load_state_dict(state["critic_optimizer"])
    if model.ent_coef_optimizer is not None:
        with torch.no_grad():
            model.log_ent_coef.copy_(state["log_ent_coef"])
        model.ent_coef_optimizer.load_state_dict(state["ent_coef_optimizer"])
    model.num_timesteps = scalars["num_timesteps"]
    model._n_updates = scalars["n_updates"]
    model._episode_num = scalars["episode_num"]
    model._current_progress_remaining = scalars["progress_remaining"]
    model._last_obs = state["last_obs"].numpy()
    model._last_episode_starts = state["last_episode_starts"].numpy()
    buffer = model.replay_buffer
    for name in _BUFFER_ARRAYS:
        stored = state["buffer"][name].numpy()
        getattr(buffer, name)[: len(stored)] = stored
    buffer.pos, buffer.full = scalars["buffer_pos"], scalars["buffer_full"]
    for name, value in scalars["monitor"].items():
        setattr(monitor, name, value)
    if time_limit is not None:
        time_limit._elapsed_steps = scalars["elapsed_steps"]
    recorder.rows.clear()
    recorder.rows.update({key: list(rows.numpy()) for key, rows in state["recorder"].items()})
    recorder._observation = state["recorder_observation"].numpy()
    recorder.recording = scalars["recording"]
    mujoco.mj_setState(env.model, env.data, state["physics"].numpy(), _PHYSICS)
    env.np_random.bit_generator.state = scalars["env_rng"]
    model.action_space.np_random.bit_generator.state = scalars["action_space_rng"]
    name, *rest = scalars["numpy_rng"]
    np.random.set_state((name, state["numpy_rng_key"].numpy().astype(np.uint32), *rest))
    version, internal, gauss = scalars["python_rng"]
    random.setstate((version, tuple(internal), gauss))
    torch.set_rng_state(state["torch_rng"])
    return state["extra"]
