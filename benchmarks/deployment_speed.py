"""
What deployment costs per regulariser, in one run: the paper's 101 x 5 evaluation and Algorithm 2's adaptation at
the 101 preferences (3 iterations of 10 trajectories each), timed for each policy on the same machine and load.

Each policy is an untrained PRMORL network of SPEC's sizes (acting costs the same before and after training) on
``MO-HalfCheetah-v2``, where episodes run to the time limit unless a policy flips the cheetah (the untrained
Diffusion policy's samples sometimes do, so the evaluation's env steps are recorded). Episodes are cut at
``--max-steps``: both costs grow about linearly with it, and the fixed cost of resetting the envs, the same for
every policy, makes the ratios to the cheapest policy at a short cut a lower bound of those at the full 500.
The Diffusion policy is timed with 50 candidates (the paper's) and with 5 (the CLI's adaptation default).

    python benchmarks/deployment_speed.py --max-steps 100 --threads 1
    python benchmarks/deployment_speed.py --policies MSEPolicy FlowPolicy --max-steps 50 --out /tmp/speed.json
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import torch as th
from core import RESULTS, Timer, provenance
from eval_speed import untrained_model

import sb3_prmorl.envs  # noqa: F401  (registers the MO-* ids)
from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.evaluation import evaluate_pareto_front

ENV_ID = "MO-HalfCheetah-v2"
#: (name, policy, candidates): the Diffusion policy at the paper's 50 candidates and the CLI's adaptation 5.
VARIANTS = (
    ("MSEPolicy", "MSEPolicy", None),
    ("DiffusionPolicy, 50 candidates", "DiffusionPolicy", 50),
    ("DiffusionPolicy, 5 candidates", "DiffusionPolicy", 5),
    ("FlowPolicy", "FlowPolicy", None),
)


def time_variant(policy: str, candidates: int | None, max_steps: int) -> dict[str, float]:
    """Seconds of the 101 x 5 evaluation and of the 101-preference adaptation, and the env steps of each."""
    model = untrained_model(ENV_ID, policy, **({} if candidates is None else {"n_action_candidates": candidates}))
    with Timer() as evaluation:
        result = evaluate_pareto_front(model, ENV_ID, n_episodes=5, bc_weight=0.5, max_steps=max_steps)
    with Timer() as adaptation:
        model.adapt_weight(ENV_ID, max_steps=max_steps, seed=0)
    n_preferences = len(result.preferences)
    return {
        "evaluation_seconds": evaluation.seconds,
        "evaluation_env_steps": int(result.episode_lengths.sum()),
        "adaptation_seconds": adaptation.seconds,
        # at most: 3 iterations x 10 trajectories per preference, each run to max_steps
        "adaptation_env_steps": 3 * 10 * n_preferences * max_steps,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    names = [name for name, _, _ in VARIANTS]
    parser.add_argument("--policies", nargs="+", default=names, help=f"a subset of {names} (policy names match all)")
    parser.add_argument("--max-steps", type=int, default=100)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=RESULTS / "deployment_speed" / "deployment_speed.json")
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    # Warm-up: the rollouts keep their envs between calls (per env id and time limit), and making 1,010 MuJoCo
    # envs is not what is measured.
    time_variant("MSEPolicy", None, args.max_steps)
    rows = {}
    for name, policy, candidates in VARIANTS:
        if name not in args.policies and policy not in args.policies:
            continue
        rows[name] = time_variant(policy, candidates, args.max_steps)
        print(
            f"{name:>32}: evaluation {rows[name]['evaluation_seconds']:.1f} s, "
            f"adaptation {rows[name]['adaptation_seconds']:.1f} s",
            flush=True,
        )
    report = {
        "env": ENV_ID,
        "max_steps": args.max_steps,
        "torch_threads": th.get_num_threads(),
        "variants": rows,
        **provenance(),
        "load_average_after": os.getloadavg(),
    }
    write_text_atomic(args.out, json.dumps(report, indent=1))
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
