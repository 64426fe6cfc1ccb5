"""
Would training K models (seeds) as one batched computation pay on this machine? A direct measurement.

Times the core of an MSE-PRMORL update (critic ensemble and actor of 3 x 400, batch 256, HalfCheetah sizes, Adam)
for one model, and for K models folded into the ensemble dimension of :class:`sb3_prmorl.policies.EnsembleLinear`
(the critic's 2 members become 2K, the actor gets K members; one batched matrix multiply per layer), and reports
the throughput ratio ``K * t(1) / t(K)``. A ratio near 1 means the update is bound by arithmetic, not by
per-kernel overhead, and batching models buys nothing here. Alternates the two in each repeat, so load changes
hit both; prints the medians.

Usage::

    python benchmarks/multi_model_speed.py [--models 3] [--threads 2] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from pathlib import Path

import torch as th
from core import RESULTS, Timer, provenance
from torch import nn

from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.policies import EnsembleLinear, VectorCritic

OBS, ACT, PREF, WIDTH, BATCH = 17, 6, 3, 400, 256


def ensemble_actor(members: int, widths: list[int]) -> nn.ModuleList:
    """``members`` MSE actors (ReLU MLPs) as ensemble layers, one batched matrix multiply per layer."""
    return nn.ModuleList(EnsembleLinear(members, i, o) for i, o in zip(widths[:-1], widths[1:], strict=True))


def act(layers: nn.ModuleList, x: th.Tensor) -> th.Tensor:
    for index, layer in enumerate(layers):
        x = layer(x)
        if index < len(layers) - 1:
            x = th.relu(x)
    return th.tanh(x)


def seconds_per_update(models: int, steps: int) -> float:
    """Wall-clock of one critic + actor update of ``models`` models batched together."""
    condition = OBS + PREF
    # The library's critic ensemble with 2 members per model; each member reads its own model's batch.
    critic = VectorCritic(condition + ACT, n_objectives=2, n_critics=2 * models, net_arch=(WIDTH,) * 3)
    actor = ensemble_actor(models, [condition, WIDTH, WIDTH, WIDTH, ACT])
    critic_opt = th.optim.Adam(critic.parameters(), fused=True)
    actor_opt = th.optim.Adam(actor.parameters(), fused=True)
    states, actions = th.randn(models, BATCH, condition), th.rand(models, BATCH, ACT) * 2 - 1

    def update() -> None:
        values = critic(th.cat((states, actions), -1).repeat_interleave(2, 0))
        critic_opt.zero_grad()
        values.pow(2).mean().backward()
        critic_opt.step()
        policy_actions = act(actor, states)
        values = critic(th.cat((states, policy_actions), -1).repeat_interleave(2, 0))
        actor_opt.zero_grad()
        (-values.mean() + (policy_actions - actions).pow(2).mean()).backward()
        actor_opt.step()

    for _ in range(3):
        update()
    with Timer() as timer:
        for _ in range(steps):
            update()
    return timer.seconds / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--models", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--out", type=Path, default=RESULTS / "multi_model_speed" / "multi_model_speed.json")
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    single, batched = [], []
    for _ in range(args.repeats):
        single.append(seconds_per_update(1, args.steps))
        batched.append(seconds_per_update(args.models, args.steps))
    ratio = args.models * statistics.median(single) / statistics.median(batched)
    result = {
        **provenance(),
        "models": args.models,
        "threads": args.threads,
        "single_ms": [round(1000 * s, 2) for s in single],
        "batched_ms": [round(1000 * s, 2) for s in batched],
        "throughput_ratio_of_medians": round(ratio, 3),
        "load_average_after": os.getloadavg(),
    }
    print(json.dumps(result, indent=1))
    write_text_atomic(args.out, json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
