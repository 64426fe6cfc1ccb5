"""Batches borrow cached envs: two open batches never share one, and closed batches give theirs back."""

import numpy as np

from sb3_prmorl import rollout
from sb3_prmorl.rollout import BatchedMOEnv, clear_env_cache, run_episodes


def test_open_batches_do_not_share_envs() -> None:
    clear_env_cache()
    first = BatchedMOEnv("MO-Swimmer-v2", 3, max_steps=5)
    second = BatchedMOEnv("MO-Swimmer-v2", 3, max_steps=5)
    assert not {id(e) for e in first.envs} & {id(e) for e in second.envs}
    kept = {id(e) for e in first.envs}
    first.close()
    third = BatchedMOEnv("MO-Swimmer-v2", 3, max_steps=5)
    assert {id(e) for e in third.envs} == kept
    second.close()
    third.close()


def test_reused_envs_give_the_same_episodes() -> None:
    clear_env_cache()

    def policy(obs: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return np.sin(obs[:, :2])

    fresh = run_episodes("MO-Swimmer-v2", policy, [1, 2], max_steps=20, backend="gymnasium")
    reused = run_episodes("MO-Swimmer-v2", policy, [1, 2], max_steps=20, backend="gymnasium")
    np.testing.assert_array_equal(fresh.returns, reused.returns)


def test_failed_batch_gives_envs_back() -> None:
    clear_env_cache()
    try:
        BatchedMOEnv("MO-Ant-v2", 2, max_steps=5, backend="mujoco")
    except ValueError:
        pass
    assert sum(len(idle) for idle in rollout._ENV_CACHE.values()) == 2
    batch = BatchedMOEnv("MO-Ant-v2", 2, max_steps=5)
    assert sum(len(idle) for idle in rollout._ENV_CACHE.values()) == 0
    assert batch.backend == "gymnasium" and len(batch.envs) == 2
    batch.close()
