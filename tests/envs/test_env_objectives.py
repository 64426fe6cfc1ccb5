"""Each env's reward vector equals its documented objectives, computed by hand from info and the action."""

import gymnasium
import numpy as np
import pytest

import sb3_prmorl.envs  # noqa: F401  (registers the ids)


def _hand_objectives(env_id: str, env, info: dict, action: np.ndarray) -> np.ndarray:
    base = env.unwrapped
    a = np.clip(action.astype(np.float64), env.action_space.low, env.action_space.high)
    energy = np.sum(a**2)
    vx = info["x_velocity"]
    if env_id == "MO-HalfCheetah-v2":
        return np.array([min(vx, 4.0) + 1.0, 5.0 - energy])
    if env_id == "MO-Swimmer-v2":
        return np.array([vx, 0.3 - 0.15 * energy])
    if env_id == "MO-Hopper-v2":
        others = 1.0 - 2e-4 * energy
        return np.array([1.5 * vx + others, 12.0 * (base.data.qpos[1] - base.init_qpos[1]) + others])
    if env_id == "MO-Hopper-3obj-v5":
        # mo-gymnasium's mo-hopper-v5: v5's survival reward is added to every objective.
        survive = info["reward_survive"]
        return np.array([vx, 10.0 * info["z_distance_from_origin"], -energy]) + survive
    if env_id == "MO-Ant-v2":
        others = 1.0 - 0.5 * energy
        return np.array([vx + others, info["y_velocity"] + others])
    # MO-Walker2d-v2 and the single-preference MOSB-*-v5 envs
    return np.array([vx + 1.0, 5.0 - energy])


@pytest.mark.parametrize("env_id", sorted(sb3_prmorl.envs.MO_ENV_SPECS))
def test_reward_vector_matches_hand_computation(env_id: str) -> None:
    env = gymnasium.make(env_id)
    env.reset(seed=3)
    env.action_space.seed(3)
    reward_space = env.unwrapped.reward_space
    assert isinstance(reward_space, gymnasium.spaces.Box)
    n_objectives = 3 if env_id == "MO-Hopper-3obj-v5" else 2
    assert reward_space.shape == (n_objectives,) and reward_space.dtype == np.float32
    for _ in range(5):
        # Scale beyond the bounds, so that the clipping of the objective is exercised.
        action = (1.5 * env.action_space.sample()).astype(np.float32)
        _, reward, terminated, _, info = env.step(action)
        assert isinstance(reward, np.ndarray) and reward.shape == (n_objectives,) and reward.dtype == np.float32
        assert isinstance(info["scalar_reward"], float)
        np.testing.assert_allclose(reward, _hand_objectives(env_id, env, info, action), rtol=1e-6, atol=1e-6)
        if terminated:
            break
