"""The solver warm start is off by default exactly where the batched backend steps the env (on for MO-Ant-v2)."""

import mujoco
import pytest

from sb3_prmorl.envs import MO_ENV_SPECS, make_env
from sb3_prmorl.rollout import BatchedMOEnv


@pytest.mark.parametrize("env_id", sorted(MO_ENV_SPECS))
def test_warm_start_default_follows_the_backend(env_id):
    env = make_env(env_id)
    base = env.unwrapped
    warm_start_disabled = bool(base.model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_WARMSTART))
    assert base.solver_warmstart == (not warm_start_disabled)
    # The batched backend steps exactly the state-only envs; they need the warm start off, the others keep it.
    assert base.solver_warmstart == (not base.state_only), env_id
    env.close()
    expected_backend = "mujoco" if base.state_only else "gymnasium"
    batch = BatchedMOEnv(env_id, 1)
    assert batch.backend == expected_backend
    batch.close()


def test_ant_is_stepped_through_gymnasium_with_the_warm_start_on():
    base = make_env("MO-Ant-v2").unwrapped
    assert base.solver_warmstart and not base.state_only
    assert not make_env("MO-Ant-v2", solver_warmstart=False).unwrapped.solver_warmstart
