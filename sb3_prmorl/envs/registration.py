"""Gymnasium ids of the vector-reward envs, and a quiet way to make them."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

import gymnasium

from sb3_prmorl.envs.quiet import quiet_mujoco_compiler


@dataclass(frozen=True)
class MOEnvSpec:
    """
    What :func:`register_envs` registers for one id.

    :param entry_point: ``"module:Class"`` of the env
    :param max_episode_steps: the time limit
    :param description: one line for the docs
    """

    entry_point: str
    max_episode_steps: int
    description: str


_MODULE = "sb3_prmorl.envs.mujoco_mo"

#: Every env id of the package. The ``MO-*-v2`` ids are the D4MORL (PGMORL) tasks rebuilt on the v5 bodies;
#: the ``MOSB-*-v5`` ids are the unmodified v5 envs with the single-preference (MOSB-style) objectives, and
#: ``MO-Hopper-3obj-v5`` the v5 Hopper with mo-gymnasium's three objectives.
#: (A distinct prefix, not ``MO-*-v5``: Gymnasium would take those for newer versions of the ``-v2`` ids.)
MO_ENV_SPECS: dict[str, MOEnvSpec] = {
    "MO-HalfCheetah-v2": MOEnvSpec(f"{_MODULE}:MOHalfCheetahEnv", 500, "D4MORL HalfCheetah: run, energy"),
    "MO-Swimmer-v2": MOEnvSpec(f"{_MODULE}:MOSwimmerEnv", 500, "D4MORL Swimmer: speed, energy"),
    "MO-Hopper-v2": MOEnvSpec(f"{_MODULE}:MOHopperEnv", 500, "D4MORL Hopper (approximation): run, jump"),
    "MO-Walker2d-v2": MOEnvSpec(f"{_MODULE}:MOWalker2dEnv", 500, "D4MORL Walker2d (approximation): run, energy"),
    "MO-Ant-v2": MOEnvSpec(f"{_MODULE}:MOAntEnv", 500, "PGMORL Ant: x speed, y speed"),
    "MOSB-HalfCheetah-v5": MOEnvSpec(f"{_MODULE}:MOSBHalfCheetahEnv", 1000, "HalfCheetah-v5: run, energy"),
    "MOSB-Hopper-v5": MOEnvSpec(f"{_MODULE}:MOSBHopperEnv", 1000, "Hopper-v5: run, energy"),
    "MOSB-Walker2d-v5": MOEnvSpec(f"{_MODULE}:MOSBWalker2dEnv", 1000, "Walker2d-v5: run, energy"),
    "MO-Hopper-3obj-v5": MOEnvSpec(f"{_MODULE}:MOHopper3ObjEnv", 1000, "Hopper-v5, mo-gymnasium's: run, jump, energy"),
}


def register_envs() -> None:
    """Register every id of :data:`MO_ENV_SPECS` with Gymnasium; ids already registered are left as they are."""
    for env_id, spec in MO_ENV_SPECS.items():
        if env_id not in gymnasium.registry:
            # The passive env checker insists on scalar rewards, so it is off (as in mo-gymnasium).
            gymnasium.register(
                id=env_id,
                entry_point=spec.entry_point,
                max_episode_steps=spec.max_episode_steps,
                disable_env_checker=True,
            )


def make_env(env_id: str, **kwargs: Any) -> gymnasium.Env:
    """
    ``gymnasium.make(env_id, **kwargs)``, with the package's ids registered and MuJoCo's compiler
    deprecation notice kept out of the terminal.

    :param env_id: a Gymnasium id (one of :data:`MO_ENV_SPECS` or any other registered id)
    :param kwargs: arguments of ``gymnasium.make`` and of the env
    :raises ValueError: for an id Gymnasium does not know
    """
    register_envs()
    if env_id not in gymnasium.registry:
        raise ValueError(
            f"unknown env id {env_id!r}; this package registers {sorted(MO_ENV_SPECS)}, "
            "other ids must be registered with Gymnasium first"
        )
    with quiet_mujoco_compiler():
        return gymnasium.make(env_id, **kwargs)


def objective_names(env_id: str) -> tuple[str, ...] | None:
    """
    The objective names of one of the package's env ids, read from its class without building the env
    (no MuJoCo model is compiled); ``None`` for an id the package does not register.

    :param env_id: a Gymnasium id
    """
    spec = MO_ENV_SPECS.get(env_id)
    if spec is None:
        return None
    module, name = spec.entry_point.split(":")
    return tuple(getattr(importlib.import_module(module), name).objective_names)


def env_spec(env: Any) -> Any:
    """The Gymnasium spec of an env, of an SB3 ``VecEnv``'s first sub-env, or ``None``."""
    spec = getattr(env, "spec", None)
    if spec is None and hasattr(env, "envs"):
        spec = getattr(env.envs[0], "spec", None)
    if spec is None and hasattr(env, "get_attr"):
        spec = env.get_attr("spec")[0]
    return spec
