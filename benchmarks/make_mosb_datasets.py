"""
Collect MOSB-style single-preference datasets (one SAC agent on the scalar reward) in the D4RL layout,
then read each back as a two-objective dataset and print its summary.

The defaults follow D4RL's sizes loosely (a medium policy after 200k SAC steps, 1M transitions per rolled-out
policy); on a 2-core CPU that is hours per env, so small budgets are for smoke runs only. The run keeps a checkpoint
(``<out>/<env>_sac_run.pt``, or ``--checkpoint``) every ``--eval-every`` SAC steps: the same command, run again
after a cut, resumes there and writes the same files as an uninterrupted run. The trained SAC policy is written
as ``<out>/<env>_medium_policy.pt`` (about 300 kB); ``--from-policy FILE`` makes the medium file again from it in
minutes, without training (the committed ones are in ``benchmarks/behaviour_policies/``).

Usage::

    python benchmarks/make_mosb_datasets.py --env MOSB-HalfCheetah-v5 --kinds medium medium-replay \\
        [--train-timesteps 200000] [--target-return 4800] [--n-steps 1000000] [--expert-timesteps 1000000] \\
        [--out benchmarks/cache]
    python benchmarks/make_mosb_datasets.py \\
        --from-policy benchmarks/behaviour_policies/MOSB-HalfCheetah-v5_medium_policy.pt [--out benchmarks/cache]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from sb3_prmorl.data.behaviour_policy import load_behaviour_policy
from sb3_prmorl.data.d4rl import load_d4rl
from sb3_prmorl.data.mosb import MOSB_KINDS, SACRecipe, collect_mosb_datasets, rollout_mosb


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--env", default="MOSB-HalfCheetah-v5")
    parser.add_argument("--kinds", nargs="+", default=list(MOSB_KINDS), choices=MOSB_KINDS)
    parser.add_argument("--train-timesteps", type=int, default=200_000)
    parser.add_argument("--n-steps", type=int, help="transitions per rolled-out policy (default: 1000000)")
    parser.add_argument("--expert-timesteps", type=int, default=None)
    parser.add_argument(
        "--target-return", type=float, help="stop the medium training at this mean return (D4RL: a third of expert)"
    )
    parser.add_argument("--eval-every", type=int, default=10_000, help="SAC steps between those evaluations")
    parser.add_argument(
        "--sac-kwargs", default="{}", help="further SAC arguments as JSON, e.g. '{\"learning_starts\": 10000}'"
    )
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--seed", type=int, help="seeds SAC, the rollouts and the evaluations (default: 0)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/cache"))
    parser.add_argument("--checkpoint", type=Path, help="the run's checkpoint (default: <out>/<env>_sac_run.pt)")
    parser.add_argument(
        "--from-policy",
        type=Path,
        help="write <out>/<env>_medium.hdf5 from this saved medium policy (its own n_steps and seed, unless "
        "--n-steps or --seed are given), without training",
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    if args.from_policy is not None:
        env_id = load_behaviour_policy(args.from_policy)[1]["env_id"]
        path = rollout_mosb(args.from_policy, args.out / f"{env_id}_medium.hdf5", args.n_steps, args.seed)
        summary = load_d4rl(path).summary()
        summary.pop("metadata")
        print(path, json.dumps(summary))
        return
    checkpoint = args.checkpoint or args.out / f"{args.env}_sac_run.pt"
    if checkpoint.exists():
        print(f"resuming from {checkpoint}")
    paths = collect_mosb_datasets(
        args.env,
        args.out,
        tuple(args.kinds),
        SACRecipe(
            train_timesteps=args.train_timesteps,
            n_steps=args.n_steps if args.n_steps is not None else 1_000_000,
            expert_timesteps=args.expert_timesteps,
            seed=args.seed if args.seed is not None else 0,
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
