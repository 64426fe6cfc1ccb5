"""An env whose spaces or objective count differ from the dataset's is refused with a clear error."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import tradeoff_dataset


class VectorRewardEnv(gym.Env):
    def __init__(self, obs_dim=2, act_dim=1, n_objectives=2):
        self.observation_space = spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        self.action_space = spaces.Box(-1, 1, (act_dim,), np.float32)
        self.reward_space = spaces.Box(-np.inf, np.inf, (n_objectives,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(self.observation_space.shape, np.float32), {}

    def step(self, action):
        return np.zeros(self.observation_space.shape, np.float32), np.zeros(2, np.float32), True, False, {}


@pytest.mark.parametrize(
    ("env", "message"),
    [
        (VectorRewardEnv(obs_dim=3), "observations have shape"),
        (VectorRewardEnv(act_dim=2), "actions have shape"),
        (VectorRewardEnv(n_objectives=3), "2 objectives, the env/model 3"),
    ],
)
def test_mismatch_raises(env, message):
    with pytest.raises(ValueError, match=message):
        PRMORL("MSEPolicy", env=env, dataset=tradeoff_dataset(50))


def test_matching_env_is_accepted():
    model = PRMORL(
        "MSEPolicy", env=VectorRewardEnv(), dataset=tradeoff_dataset(50), policy_kwargs={"critic_arch": (8,)}
    )
    assert model.n_objectives == 2


def test_no_dataset_and_no_env_raises():
    with pytest.raises(ValueError, match="needs a dataset"):
        PRMORL("MSEPolicy")
