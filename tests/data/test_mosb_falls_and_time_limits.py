"""
A hopper's fall and a time-limit cut stay apart from a D4RL-style MOSB file to the buffer to the critic target:
the fall is a terminal that stops bootstrapping, the cut a timeout that bootstraps.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.data.d4rl import load_d4rl
from sb3_prmorl.toy import small_policy_kwargs
from tests._data_helpers import save_rollout_d4rl

GAMMA = 0.9
#: The time limit of the second episode, shorter than the first episode's fall.
LIMIT = 4


def _episode(max_steps: int | None, seed: int) -> dict[str, list]:
    """One Hopper-v5 episode under a scripted action that makes it fall (a forward lean), with D4RL's columns."""
    env = gym.make("Hopper-v5", max_episode_steps=max_steps)
    rows: dict[str, list] = {k: [] for k in ("obs", "next_obs", "act", "rew", "term", "trunc", "qpos", "qvel")}
    obs, _ = env.reset(seed=seed)
    for _ in range(1000):
        data = env.unwrapped.data
        rows["qpos"].append(data.qpos.copy())
        rows["qvel"].append(data.qvel.copy())
        action = np.array([1.0, -1.0, 1.0], dtype=np.float32)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        for key, value in (("obs", obs), ("next_obs", next_obs), ("act", action), ("rew", reward)):
            rows[key].append(value)
        rows["term"].append(terminated)
        rows["trunc"].append(truncated)
        obs = next_obs
        if terminated or truncated:
            break
    env.close()
    return rows


def _fall_then_cut(tmp_path):
    fall, cut = _episode(None, seed=0), _episode(LIMIT, seed=1)
    assert fall["term"][-1] and not fall["trunc"][-1] and len(fall["obs"]) > LIMIT, "the first episode must fall"
    assert cut["trunc"][-1] and not cut["term"][-1] and len(cut["obs"]) == LIMIT, "the second must be cut"
    rows = {key: np.array(fall[key] + cut[key]) for key in fall}
    path = save_rollout_d4rl(tmp_path / "hopper.hdf5", rows, "Hopper-v5")
    return load_d4rl(path), len(fall["obs"])


def test_the_loader_keeps_the_fall_apart_from_the_time_limit(tmp_path):
    dataset, fall_length = _fall_then_cut(tmp_path)
    assert dataset.n_objectives == 2  # the MOSB objectives, computed from the file
    assert dataset.trajectory_lengths.tolist() == [fall_length, LIMIT]
    ends = np.cumsum(dataset.trajectory_lengths) - 1
    assert dataset.terminals.tolist() == [i == ends[0] for i in range(dataset.n_transitions)]
    assert dataset.timeouts.tolist() == [i == ends[1] for i in range(dataset.n_transitions)]


def test_the_critic_target_bootstraps_through_the_time_limit_only(tmp_path):
    dataset, _ = _fall_then_cut(tmp_path)
    # No target smoothing noise, so that the bootstrapped value can be computed again here.
    policy_kwargs = {**small_policy_kwargs("MSEPolicy"), "target_policy_noise": 0.0}
    model = PRMORL("MSEPolicy", dataset=dataset, gamma=GAMMA, seed=0, policy_kwargs=policy_kwargs)
    ends = th.as_tensor(np.cumsum(dataset.trajectory_lengths) - 1)
    assert model.replay_buffer.dones[ends].flatten().tolist() == [1.0, 0.0]
    batch = model.replay_buffer.gather(ends)
    with th.no_grad():
        target = model._critic_target(batch)
        next_conditions = model._conditions(batch.next_observations, batch.preferences, batch.bc_weights)
        values = model.critic_target(
            model.policy.critic_input(next_conditions, model.policy.target_actions(next_conditions))
        )
    pessimistic = (values * batch.preferences).sum(dim=-1).argmin(dim=0)
    next_value = values[pessimistic, th.arange(2)]
    assert next_value.abs().min() > 1e-3, "a zero next value would hide the bootstrap"
    # The fall's target is its reward alone; the cut's adds the discounted value of its next state.
    np.testing.assert_allclose(target[0].numpy(), batch.rewards[0].numpy(), rtol=1e-6)
    np.testing.assert_allclose(target[1].numpy(), (batch.rewards[1] + GAMMA * next_value[1]).numpy(), rtol=1e-5)
