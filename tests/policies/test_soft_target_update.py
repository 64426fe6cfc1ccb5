"""The soft target update moves each target parameter a fraction tau of the way to its online parameter."""

from __future__ import annotations

import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset

TAU = 0.1


def test_targets_move_tau_towards_the_online_networks():
    model = PRMORL(
        "MSEPolicy", dataset=tradeoff_dataset(50), tau=TAU, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy")
    )
    pairs = {"critic": (model.critic, model.critic_target), "actor": (model.actor, model.actor_target)}
    with th.no_grad():
        for online, target in pairs.values():
            for parameter in online.parameters():
                parameter.fill_(-1.0)
            for parameter in target.parameters():
                parameter.fill_(2.0)
    model._update_targets()
    # (1 - tau) * 2 + tau * (-1); with tau and 1 - tau swapped it would be -0.7.
    expected = (1.0 - TAU) * 2.0 + TAU * -1.0
    for name, (_, target) in pairs.items():
        values = th.cat([parameter.flatten() for parameter in target.parameters()])
        assert th.allclose(values, th.full_like(values, expected)), (name, values.unique())
