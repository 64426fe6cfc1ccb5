"""
Time to B: wall-clock from ``PRMORL(...)`` to a model whose adapted 101 x 5 front beats the behaviour data's.

For each seed: build the model, then repeatedly train ``--every`` gradient steps, adapt ``w_bc`` at all 101
preferences (Algorithm 2) and evaluate the 101 x 5 front, until its hypervolume reaches B (the dataset's own
non-dominated returns) or ``--max-steps`` is spent. Every second counts: construction, training, and each
adaptation and evaluation made only to decide whether to stop. Writes one JSON with the per-seed times, the
checkpoints tried and their Hv, and the median.

Usage::

    python benchmarks/time_to_b.py --dataset benchmarks/cache/MO-HalfCheetah-v2_1000_amateur_uniform.h5 \\
        --policy MSEPolicy --threads 2 --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import numpy as np
import torch as th
from d4morl_benchmark import D4MORL_ETA, code_version, machine_info

from sb3_prmorl import PRMORL, evaluate_pareto_front, load_dataset
from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.cli import behaviour_row


def time_to_b(dataset, policy: str, seed: int, behaviour_hv: float, args: argparse.Namespace) -> dict:
    """One seed's run: the seconds until the adapted front's Hv reaches ``behaviour_hv`` (``None``: never)."""
    start = time.perf_counter()
    model = PRMORL(policy, dataset=dataset, seed=seed, device="cpu", bc_scale=D4MORL_ETA[policy])
    tried = []
    while model.num_timesteps < args.max_steps:
        model.learn(args.every, reset_num_timesteps=False)
        model.bc_weights = None
        model.adapt_weight(seed=seed + 1)
        front = evaluate_pareto_front(model, seed=seed)
        elapsed = time.perf_counter() - start
        tried.append({"step": model.num_timesteps, "hypervolume": front.hypervolume, "seconds": elapsed})
        print(f"  seed {seed} @ {model.num_timesteps}: Hv {front.hypervolume:.4g} at {elapsed:.0f} s", flush=True)
        if front.hypervolume >= behaviour_hv:
            return {"seed": seed, "seconds_to_b": elapsed, "checkpoints": tried}
    return {"seed": seed, "seconds_to_b": None, "checkpoints": tried}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--dataset", required=True, help="a dataset file (e.g. from benchmarks/d4morl_datasets.py)")
    parser.add_argument("--policy", default="MSEPolicy")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--every", type=int, default=2500, help="gradient steps between two checks")
    parser.add_argument("--max-steps", type=int, default=20_000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/time_to_b.json"))
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    dataset = load_dataset(args.dataset)
    behaviour_hv = behaviour_row(dataset, np.zeros(dataset.n_objectives))[1]
    print(f"B = {behaviour_hv:.4g}", flush=True)
    load_start = os.getloadavg()
    runs = [time_to_b(dataset, args.policy, seed, behaviour_hv, args) for seed in args.seeds]
    reached = [run["seconds_to_b"] for run in runs if run["seconds_to_b"] is not None]
    result = {
        "dataset": args.dataset,
        "policy": args.policy,
        "behaviour_hv": behaviour_hv,
        "every": args.every,
        "runs": runs,
        "median_seconds_to_b": statistics.median(reached) if len(reached) == len(runs) else None,
        "load_average_start": load_start,
        "load_average_end": os.getloadavg(),
        "code": code_version(),
        "machine": machine_info(),
    }
    print(json.dumps({k: result[k] for k in ("median_seconds_to_b", "load_average_start")}), flush=True)
    write_text_atomic(args.out, json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
