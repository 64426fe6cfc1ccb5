"""
Vector-reward MuJoCo envs: the D4MORL (PGMORL) tasks and single-preference variants on Gymnasium v5.

Importing this package registers the ids of :data:`MO_ENV_SPECS` with Gymnasium.
"""

from sb3_prmorl.envs.mujoco_mo import (
    MOAntEnv,
    MOHalfCheetahEnv,
    MOHopper3ObjEnv,
    MOHopperEnv,
    MOMujocoMixin,
    MOSBHalfCheetahEnv,
    MOSBHopperEnv,
    MOSBWalker2dEnv,
    MOSwimmerEnv,
    MOWalker2dEnv,
)
from sb3_prmorl.envs.quiet import quiet_mujoco_compiler
from sb3_prmorl.envs.registration import (
    MO_ENV_SPECS,
    MOEnvSpec,
    env_spec,
    make_env,
    objective_names,
    register_envs,
)

register_envs()

__all__ = [
    "MO_ENV_SPECS",
    "MOAntEnv",
    "MOEnvSpec",
    "MOHalfCheetahEnv",
    "MOHopper3ObjEnv",
    "MOHopperEnv",
    "MOMujocoMixin",
    "MOSBHalfCheetahEnv",
    "MOSBHopperEnv",
    "MOSBWalker2dEnv",
    "MOSwimmerEnv",
    "MOWalker2dEnv",
    "env_spec",
    "make_env",
    "objective_names",
    "quiet_mujoco_compiler",
    "register_envs",
]
