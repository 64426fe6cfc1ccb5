"""predict z-scores raw observations with the dataset's state statistics before the actor sees them."""

from __future__ import annotations

import numpy as np
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.policies import OBS_STD_EPS
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


def test_predict_feeds_the_actor_z_scored_observations():
    dataset = tradeoff_dataset(50)
    model = PRMORL("MSEPolicy", dataset=dataset, use_bf16=False, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    np.testing.assert_allclose(model.policy.obs_mean.numpy(), dataset.observations.mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(model.policy.obs_std.numpy(), dataset.observations.std(axis=0) + OBS_STD_EPS, rtol=1e-5)

    # Statistics far from (0, 1), so that raw and z-scored observations lead to different actions.
    mean, std = np.array([3.0, -2.0]), np.array([0.5, 4.0])
    model.policy.set_observation_statistics(mean, std)
    observations = np.array([[3.5, -6.0], [1.0, 2.0], [3.0, -2.0]])
    actions, _ = model.predict(observations, [0.3, 0.7], bc_weight=0.6)

    features = np.tile([0.3, 0.7, 0.6], (3, 1))  # (w, w_bc), the default preference_input

    def actor(states: np.ndarray) -> np.ndarray:
        with th.no_grad():
            return model.actor.sample(th.as_tensor(np.hstack((states, features)), dtype=th.float32)).numpy()

    expected = actor((observations - mean) / (std + OBS_STD_EPS))
    assert np.abs(actor(observations) - expected).max() > 1e-2, "raw observations should act differently"
    np.testing.assert_allclose(actions, expected, atol=1e-6)
