"""
A trained SAC behaviour policy of a MOSB collection, kept as a small file so that its data can be made again
without training.

D4RL's medium data are rollouts of one partly trained SAC agent. Training it takes an hour or more on a CPU, and
the same seeded recipe trains another agent on another kind of CPU, so the agent itself is what makes the data
reproducible. :func:`save_behaviour_policy` keeps only what acting needs (the actor's weights, its SB3
``policy_kwargs`` and where it came from) in one ``torch.save`` file that :func:`load_behaviour_policy` reads with
``weights_only=True``: opening it runs no code from the file. A HalfCheetah actor of SB3's default size is about
300 kB.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import torch

from sb3_prmorl._io import atomic_path, load_versioned_state

__all__ = [
    "BEHAVIOUR_POLICY_FORMAT",
    "as_json_argument",
    "behaviour_policy_sha256",
    "load_behaviour_policy",
    "save_behaviour_policy",
]

#: The format's version, stored in the file; another version is refused.
BEHAVIOUR_POLICY_FORMAT = 1


def as_json_argument(value: dict[str, Any], name: str) -> str:
    """
    Arguments that rebuild a behaviour policy (its SB3 ``policy_kwargs``, its env's arguments) as the JSON its
    file stores them in.

    :param value: e.g. ``{"net_arch": [256, 256]}``
    :param name: what they are, for the error
    :raises ValueError: for arguments JSON cannot hold (a class such as ``activation_fn``); a collection checks
        this before it trains
    """
    try:
        return json.dumps(value, sort_keys=True)
    except TypeError as error:
        raise ValueError(f"{name} = {value!r}: the behaviour policy file stores them as JSON, and {error}") from error


def behaviour_policy_sha256(path: str | os.PathLike[str]) -> str:
    """The SHA-256 of a behaviour policy file, which the data rolled out from it record."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def save_behaviour_policy(
    path: str | os.PathLike[str],
    model: Any,
    env_id: str,
    env_kwargs: dict[str, Any],
    about: dict[str, Any],
    rollout_torch_rng: torch.Tensor,
) -> Path:
    """
    Write a SAC agent's actor and what rebuilds it and its rollouts, in one atomic replace.

    :param path: the ``.pt`` file to write
    :param model: the trained ``stable_baselines3.SAC``
    :param env_id: the env it acts in, e.g. ``"MOSB-HalfCheetah-v5"``
    :param env_kwargs: arguments of that env (JSON values)
    :param about: where it came from (its training steps, evaluations, recipe), as JSON values
    :param rollout_torch_rng: the state of torch's generator that its rollouts in the run started from
    :return: the path written
    """
    state = {
        "format": BEHAVIOUR_POLICY_FORMAT,
        "env_id": env_id,
        "env_kwargs": as_json_argument(env_kwargs, "env_kwargs"),
        "policy_kwargs": as_json_argument(dict(model.policy_kwargs), "sac_kwargs['policy_kwargs']"),
        "about": json.dumps(about, sort_keys=True),
        "actor": {key: value.detach().cpu().clone() for key, value in model.actor.state_dict().items()},
        "rollout_torch_rng": rollout_torch_rng.clone(),
    }
    with atomic_path(path) as tmp:
        torch.save(state, tmp)
    return Path(path)


def load_behaviour_policy(path: str | os.PathLike[str]) -> tuple[Any, dict[str, Any]]:
    """
    Rebuild a behaviour policy written by :func:`save_behaviour_policy`, with torch's restricted unpickler.

    :param path: the file
    :return: a ``stable_baselines3.SAC`` whose actor is the saved one (its critics are untrained; ``predict``
        uses only the actor), and the file's description: ``env_id``, ``env_kwargs``, ``about``,
        ``rollout_torch_rng`` and ``sha256`` of the file
    :raises ValueError: for a file that is no behaviour policy, of another format version, or whose weights do
        not fit the actor its arguments build
    """
    from stable_baselines3 import SAC

    from sb3_prmorl.envs import make_env

    state = load_versioned_state(path, "behaviour policy file", BEHAVIOUR_POLICY_FORMAT)
    env_kwargs = json.loads(state["env_kwargs"])
    env = make_env(state["env_id"], **env_kwargs)
    # A one-transition buffer: the agent only acts, and SB3's default buffer would take gigabytes. Building the
    # networks draws from torch's generator, which the caller gets back as it was.
    with torch.random.fork_rng(devices=[]):
        model = SAC("MlpPolicy", env, buffer_size=1, policy_kwargs=json.loads(state["policy_kwargs"]), device="cpu")
    try:
        model.actor.load_state_dict(state["actor"])
    except RuntimeError as error:
        raise ValueError(f"{path}: the saved actor does not fit its own policy_kwargs ({error})") from error
    description = {
        "env_id": state["env_id"],
        "env_kwargs": env_kwargs,
        "about": json.loads(state["about"]),
        "rollout_torch_rng": state["rollout_torch_rng"],
        "sha256": behaviour_policy_sha256(path),
    }
    return model, description
