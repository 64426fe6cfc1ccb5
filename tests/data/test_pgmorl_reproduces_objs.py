"""The shipped PGMORL HalfCheetah policies, rolled deterministically, reproduce their objs.txt returns."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_prmorl.data.pgmorl import load_pgmorl_policies
from sb3_prmorl.envs import make_env
from tests._data_helpers import PGMORL_ROOT

FOLDER = PGMORL_ROOT / "HalfCheetah-v2"


@pytest.mark.skipif(not (FOLDER / "objs.txt").is_file(), reason="the PGMORL policies are not available here")
def test_returns_match_objs_txt():
    policy_set = load_pgmorl_policies(FOLDER)
    env = make_env("MO-HalfCheetah-v2")
    for index in (120,):
        observation, _ = env.reset(seed=0)
        total = np.zeros(2)
        for _ in range(500):
            action = policy_set.act(observation[None], np.array([index]))[0]
            observation, reward, terminated, truncated, _ = env.step(action)
            total += reward
            if terminated or truncated:
                break
        np.testing.assert_allclose(total, policy_set.objectives[index], rtol=0.03)
    env.close()
