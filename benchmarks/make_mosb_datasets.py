"""
Collect MOSB-style single-preference datasets (one SAC agent on the scalar reward) in the D4RL layout,
then read each back as a two-objective dataset and print its summary.

The defaults follow D4RL's sizes loosely (a medium policy after 200k SAC steps, 1M transitions per rolled-out
policy); on a 2-core CPU that is hours per env, so small budgets are for smoke runs only. The run keeps a checkpoint
(``<out>/<env>_sac_run.pt``, or ``--checkpoint``) every ``--eval-every`` SAC steps: the same command, run again
after a cut, resumes there and writes the same files as an uninterrupted run.

Usage::

    python benchmarks/make_mosb_datasets.py --env MOSB-HalfCheetah-v5 --kinds medium medium-replay \\
        [--train-timesteps 200000] [--target-return 4800] [--n-steps 1000000] [--expert-timesteps 1000000] \\
        [--out benchmarks/cache]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from sb3_prmorl.data.d4rl import load_d4rl
from sb3_prmorl.data.mosb import MOSB_KINDS, SACRecipe, collect_mosb_datasets


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--env", default="MOSB-HalfCheetah-v5")
    parser.add_argument("--kinds", nargs="+", default=list(MOSB_KINDS), choices=MOSB_KINDS)
    parser.add_argument("--train-timesteps", type=int, default=200_000)
    parser.add_argument("--n-steps", type=int, default=1_000_000)
    parser.add_argument("--expert-timesteps", type=int, default=None)
    parser.add_argument(
        "--target-return", type=float, help="stop the medium training at this mean return (D4RL: a third of expert)"
    )
    parser.add_argument("--eval-every", type=int, default=10_000, help="SAC steps between those evaluations")
    parser.add_argument(
        "--sac-kwargs", default="{}", help="further SAC arguments as JSON, e.g. '{\"learning_starts\": 10000}'"
    )
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/cache"))
    parser.add_argument("--checkpoint", type=Path, help="the run's checkpoint (default: <out>/<env>_sac_run.pt)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    checkpoint = args.checkpoint or args.out / f"{args.env}_sac_run.pt"
    if checkpoint.exists():
        print(f"resuming from {checkpoint}")
    paths = collect_mosb_datasets(
        args.env,
        args.out,
        tuple(args.kinds),
        SACRecipe(
            train_timesteps=args.train_timesteps,
            n_steps=args.n_steps,
            expert_timesteps=args.expert_timesteps,
            seed=args.seed,
            target_return=args.target_return,
            eval_every=args.eval_every,
            sac_kwargs=json.loads(args.sac_kwargs),
        ),
        checkpoint=checkpoint,
    )
    for path in paths.values():
        summary = load_d4rl(path).summary()
        summary.pop("metadata")
        print(path, json.dumps(summary))


if __name__ == "__main__":
    main()
