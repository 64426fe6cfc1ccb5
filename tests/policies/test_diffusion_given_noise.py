"""The Diffusion policy acts on given noise as it acts on the noise it draws itself."""

import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


def test_given_noise_is_the_default_draws():
    # The documented order of the noise: the starting x_T of every chain, then each step's draw.
    model = PRMORL(
        "DiffusionPolicy", dataset=tradeoff_dataset(50), n_action_candidates=4, use_bf16=False, seed=0,
        policy_kwargs=small_policy_kwargs("DiffusionPolicy"),
    )  # fmt: skip
    policy = model.policy
    states, candidates, steps = 8, 4, policy.actor.n_steps
    conditions = th.randn(states, policy.obs_dim + 3)
    preferences = th.full((states, 2), 0.5)
    th.manual_seed(7)
    expected = policy.act(conditions, preferences)
    th.manual_seed(7)
    draws = th.stack([th.randn(states * candidates, 1) for _ in range(steps)], dim=1)
    noise = draws.view(states, candidates, steps, 1)
    assert th.equal(policy.act(conditions, preferences, noise=noise), expected)
