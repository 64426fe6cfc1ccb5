"""run_episodes names bad input: backends, seeds, and a policy's actions."""

import numpy as np
import pytest

from sb3_prmorl.rollout import BatchedMOEnv, run_episodes


def _zeros(obs: np.ndarray, idx: np.ndarray) -> np.ndarray:
    return np.zeros((len(idx), 2), dtype=np.float32)


def test_unknown_backend() -> None:
    with pytest.raises(ValueError, match="backend must be one of"):
        run_episodes("MO-Swimmer-v2", _zeros, [0], backend="jax")


def test_mujoco_backend_refuses_ant() -> None:
    with pytest.raises(ValueError, match="backend 'mujoco' cannot step MO-Ant-v2"):
        run_episodes("MO-Ant-v2", _zeros, [0], max_steps=2, backend="mujoco")
    assert BatchedMOEnv("MO-Ant-v2", 1).backend == "gymnasium"
    assert BatchedMOEnv("MO-Swimmer-v2", 1).backend == "mujoco"
    assert BatchedMOEnv("MO-Swimmer-v2", 1, env_kwargs={"solver_warmstart": True}).backend == "gymnasium"


def test_bad_seeds() -> None:
    with pytest.raises(ValueError, match="seeds must be a non-empty"):
        run_episodes("MO-Swimmer-v2", _zeros, [])
    with pytest.raises(ValueError, match="seeds must be a non-empty"):
        run_episodes("MO-Swimmer-v2", _zeros, [0.5])


def test_bad_action_shape() -> None:
    with pytest.raises(ValueError, match=r"actions of shape \(2, 2\) for 2 observations, got \(2, 3\)"):
        run_episodes("MO-Swimmer-v2", lambda o, i: np.zeros((len(i), 3)), [0, 1], max_steps=3)


def test_nan_actions() -> None:
    with pytest.raises(ValueError, match="NaN or inf actions"):
        run_episodes("MO-Swimmer-v2", lambda o, i: np.full((len(i), 2), np.nan), [0], max_steps=3)
