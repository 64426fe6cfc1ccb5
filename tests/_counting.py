"""Count the batched rollouts that evaluation and adaptation start (they all go through one run_episodes)."""

from __future__ import annotations

import pytest

import sb3_prmorl.rollout as rollout


def count_rollouts(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Patch run_episodes to record the number of episodes of each call; return the record."""
    sizes: list[int] = []
    original = rollout.run_episodes

    def counting(env_id, policy, seeds, *args, **kwargs):
        sizes.append(len(seeds))
        return original(env_id, policy, seeds, *args, **kwargs)

    monkeypatch.setattr(rollout, "run_episodes", counting)
    return sizes
