"""run_episodes calls the policy once per time step, for exactly the episodes still running."""

import numpy as np
import pytest

from sb3_prmorl.rollout import run_episodes


@pytest.mark.parametrize("backend", ["gymnasium", "mujoco"])
def test_one_call_per_step_with_running_rows(backend: str) -> None:
    calls: list[tuple[np.ndarray, np.ndarray]] = []
    rng = np.random.default_rng(1)

    def policy(obs: np.ndarray, idx: np.ndarray) -> np.ndarray:
        calls.append((obs.copy(), idx.copy()))
        return rng.uniform(-2.0, 2.0, size=(len(idx), 3)).astype(np.float32)

    # MO-Hopper-v2 falls over after a varying number of random steps.
    batch = run_episodes("MO-Hopper-v2", policy, [5, 6, 7, 8, 9], max_steps=60, backend=backend)
    assert len(calls) == batch.lengths.max()
    for t, (obs, idx) in enumerate(calls):
        assert obs.dtype == np.float32 and obs.shape == (len(idx), 11)
        assert idx.dtype == np.int64
        np.testing.assert_array_equal(idx, np.flatnonzero(batch.lengths > t))
    assert batch.returns.shape == (5, 2) and batch.returns.dtype == np.float64
    assert batch.lengths.dtype == np.int64
    assert batch.trajectories is None
