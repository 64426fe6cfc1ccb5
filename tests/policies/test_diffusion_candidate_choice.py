"""The Diffusion policy acts with the candidate of the highest ``min over critics of w . Q`` (issue 15).

Fixed candidates and a critic of known values per candidate: the table is such that the mean or the maximum over
critics, the first critic alone, unweighted objectives or the other state's preference would each pick another one.
"""

from __future__ import annotations

import numpy as np
import torch as th
from torch import nn

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset

#: The candidate actions; the second state gets them in reverse order.
CANDIDATES = th.tensor([-0.6, -0.2, 0.2, 0.6])
#: Q of each critic (rows), candidate and objective.
VALUES = th.tensor(
    [
        [[5.0, 2.0], [2.0, 8.0], [0.0, 6.0], [7.0, 2.0]],
        [[1.0, 1.0], [5.0, 0.0], [7.0, 4.0], [1.0, 8.0]],
    ]
)
PREFERENCES = np.array([[0.8, 0.2], [0.2, 0.8]])
#: min over critics of w . Q: (1.0, 3.2, 1.2, 2.4) and (1.0, 1.0, 4.6, 3.0).
BEST = [1, 2]


class CandidateCritic(nn.Module):
    """Each member's value vector of a candidate action, looked up in :data:`VALUES`."""

    def forward(self, inputs: th.Tensor, members: slice = slice(None), detach_params: bool = False) -> th.Tensor:
        candidate = (inputs[:, -1:] - CANDIDATES).abs().argmin(dim=1)
        return VALUES[:, candidate][members]


def test_the_table_tells_the_rules_apart():
    for preference, best in zip(PREFERENCES, BEST, strict=True):
        scores = (VALUES.numpy() * preference).sum(axis=2)
        assert scores.min(axis=0).argmax() == best
        other_rules = {
            "mean of critics": scores.mean(axis=0),
            "max of critics": scores.max(axis=0),
            "critic 0 only": scores[0],
            "objectives unweighted": VALUES.numpy().sum(axis=2).min(axis=0),
        }
        for rule, values in other_rules.items():
            assert values.argmax() != best, rule
    assert BEST[0] != BEST[1], "each state must need its own preference"


def test_the_candidate_of_the_highest_pessimistic_utility_is_chosen(monkeypatch):
    model = PRMORL(
        "DiffusionPolicy",
        dataset=tradeoff_dataset(50),
        n_action_candidates=len(CANDIDATES),
        use_bf16=False,
        seed=0,
        policy_kwargs=small_policy_kwargs("DiffusionPolicy"),
    )

    def sample(condition: th.Tensor, noise: th.Tensor | None = None) -> th.Tensor:
        assert condition.shape[0] == 2 * len(CANDIDATES)  # both states' candidates in one chain
        return th.cat((CANDIDATES, CANDIDATES.flip(0))).unsqueeze(1)

    monkeypatch.setattr(model.policy.actor, "sample", sample)
    monkeypatch.setattr(model.policy, "critic", CandidateCritic())
    actions, _ = model.predict(np.zeros((2, 2)), PREFERENCES, bc_weight=0.5)
    np.testing.assert_allclose(actions[:, 0], CANDIDATES[BEST].numpy(), atol=1e-6)
