"""
Time to B: wall-clock from ``PRMORL(...)`` to a model whose adapted 101 x 5 front beats the behaviour data's.

For each seed: build the model, then repeatedly train ``--every`` gradient steps, adapt ``w_bc`` at all 101
preferences (Algorithm 2) and evaluate the 101 x 5 front, until its hypervolume reaches B (the dataset's own
non-dominated returns) or ``--max-steps`` is spent. Every second counts: construction, training, and each
adaptation and evaluation made only to decide whether to stop. Writes one JSON with the per-seed times (split
into training, adaptation and evaluation), the checkpoints tried and their Hv, and the median (a seed that never
reached B counting as slower than any that did); it is rewritten after each seed, and a rerun with the same
settings skips the seeds already there.

Models take the library's defaults and its default precision
(bfloat16 where the CPU runs it fast; ``--fp32`` or ``--bf16`` to choose). The Diffusion policy's
adaptation runs 6 times the episodes of an evaluation (3 iterations x 10 trajectories against 5 episodes), so
``--adapt-candidates`` can adapt with fewer sampled actions than the front is evaluated with, and
``--adapt-preferences N`` adapts at an N-point grid only (the adapted table interpolates ``w_bc`` between them,
:class:`~sb3_prmorl.bc_weights.BCWeightTable`), about 101 / N times cheaper.

Usage::

    python benchmarks/time_to_b.py --dataset benchmarks/cache/MO-HalfCheetah-v2_1000_amateur_uniform.h5 \\
        --policy MSEPolicy --threads 2 --seeds 0 1 2
    python benchmarks/time_to_b.py --dataset ... --policy DiffusionPolicy --every 10000 --candidates 10 \\
        --adapt-candidates 5 --adapt-preferences 21 --compile \
        --out benchmarks/results/time_to_b/time_to_b_diffusion_compiled.json
    python benchmarks/time_to_b.py --dataset ... --policy FlowPolicy --learning-rate 1e-3 \\
        --out benchmarks/results/time_to_b/time_to_b_flow_lr1e-3.json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
from pathlib import Path

import numpy as np
import torch as th
from core import RESULTS, Timer, add_thread_option, provenance

from sb3_prmorl import PRMORL, evaluate_pareto_front, load_dataset
from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.cli import behaviour_row
from sb3_prmorl.precision import bf16_is_fast
from sb3_prmorl.preferences import evaluation_preferences

POLICIES = tuple(PRMORL.policy_aliases)


def time_to_b(dataset, seed: int, behaviour_hv: float, args: argparse.Namespace) -> dict:
    """One seed's run: the seconds until the adapted front's Hv reaches ``behaviour_hv`` (``None``: never)."""
    total = Timer()  # construction, training, adaptation and evaluation
    with total:
        kwargs = {"n_action_candidates": args.candidates} if args.policy == "DiffusionPolicy" else {}
        if args.learning_rate is not None:
            kwargs["learning_rate"] = args.learning_rate
        model = PRMORL(
            args.policy, dataset=dataset, seed=seed, device="cpu", use_bf16=args.bf16, compile_update=args.compile,
            **kwargs,
        )  # fmt: skip
    adapt_grid = None if args.adapt_preferences is None else evaluation_preferences(2, args.adapt_preferences - 1)
    tried = []
    while model.num_timesteps < args.max_steps:
        training, adapting, evaluating = Timer(), Timer(), Timer()
        with total:
            with training:
                model.learn(args.every, reset_num_timesteps=False)
            with adapting:
                if args.adapt_candidates is not None:
                    model.n_action_candidates = args.adapt_candidates
                model.adapt_weight(preference=adapt_grid, seed=seed + 1, replace=True)
                if args.adapt_candidates is not None:
                    model.n_action_candidates = args.candidates
            with evaluating:
                front = evaluate_pareto_front(model, seed=seed)
        elapsed = total.seconds
        tried.append({
            "step": model.num_timesteps, "hypervolume": front.hypervolume, "seconds": elapsed,
            "train_seconds": training.seconds, "adapt_seconds": adapting.seconds,
            "evaluate_seconds": evaluating.seconds, "load_average": os.getloadavg()[0],
        })  # fmt: skip
        print(f"  seed {seed} @ {model.num_timesteps}: Hv {front.hypervolume:.4g} at {elapsed:.0f} s", flush=True)
        if front.hypervolume >= behaviour_hv:
            return {"seed": seed, "seconds_to_b": elapsed, "checkpoints": tried}
    return {"seed": seed, "seconds_to_b": None, "checkpoints": tried}


def median_seconds_to_b(runs: list[dict], n_seeds: int) -> float | None:
    """
    The median of the seeds' seconds to B, a seed that never reached B counting as slower than every seed that
    did (so the median is known while more than half of them reached it).

    :param runs: the finished seeds' runs (``seconds_to_b`` ``None``: B not reached within ``--max-steps``)
    :param n_seeds: how many seeds were asked for (the median waits until all of them have run)
    :return: the median, or ``None`` when seeds are missing or the median seed did not reach B
    """
    if len(runs) < n_seeds:
        return None
    median = statistics.median(math.inf if run["seconds_to_b"] is None else run["seconds_to_b"] for run in runs)
    return None if math.isinf(median) else median


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--dataset", required=True, help="a dataset file (e.g. from benchmarks/d4morl_datasets.py)")
    parser.add_argument("--policy", default="MSEPolicy", choices=POLICIES)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--every", type=int, default=2500, help="gradient steps between two checks")
    parser.add_argument("--max-steps", type=int, default=20_000)
    add_thread_option(parser, default=2)
    precision = parser.add_mutually_exclusive_group()
    precision.add_argument("--fp32", dest="bf16", action="store_false", default=None, help="float32 throughout")
    precision.add_argument("--bf16", dest="bf16", action="store_true", help="bfloat16 autocast throughout")
    parser.add_argument("--candidates", type=int, default=50, help="Diffusion: sampled actions per state")
    parser.add_argument(
        "--adapt-candidates",
        type=int,
        help="Diffusion: sampled actions per state while adapting (default: --candidates)",
    )
    parser.add_argument(
        "--adapt-preferences",
        type=int,
        help="adapt w_bc at this many evenly spaced preferences (2 objectives), interpolated between (default: 101)",
    )
    parser.add_argument(
        "--compile",
        action="store_true",
        help="compile the update (compile_update=True); its compilation counts as training time",
    )
    parser.add_argument(
        "--learning-rate", type=float, help="Adam rate of actor and critic (default: the policy's default)"
    )
    parser.add_argument("--out", type=Path, default=RESULTS / "time_to_b" / "time_to_b.json")
    args = parser.parse_args()
    if args.adapt_candidates is not None and args.policy != "DiffusionPolicy":
        parser.error("--adapt-candidates applies to DiffusionPolicy only")
    if args.adapt_preferences is not None and args.adapt_preferences < 2:
        parser.error(f"--adapt-preferences needs at least 2 preferences, got {args.adapt_preferences}")
    th.set_num_threads(args.threads)
    dataset = load_dataset(args.dataset)
    if args.adapt_preferences is not None and dataset.n_objectives != 2:
        parser.error(f"--adapt-preferences is for 2 objectives, {args.dataset} has {dataset.n_objectives}")
    behaviour_hv = behaviour_row(dataset, np.zeros(dataset.n_objectives))[1]
    print(f"B = {behaviour_hv:.4g}", flush=True)
    settings = {
        "dataset": args.dataset, "data_fingerprint": dataset.fingerprint(), "policy": args.policy,
        "behaviour_hv": behaviour_hv, "every": args.every,
        "max_steps": args.max_steps, "threads": args.threads,
        "bf16": bf16_is_fast("cpu") if args.bf16 is None else args.bf16,
        "candidates": args.candidates if args.policy == "DiffusionPolicy" else None,
        "adapt_candidates": args.adapt_candidates,
        **({} if args.adapt_preferences is None else {"adapt_preferences": args.adapt_preferences}),
        **({"compile_update": True} if args.compile else {}),
        **({} if args.learning_rate is None else {"learning_rate": args.learning_rate}),
    }  # fmt: skip
    # Resumable: a file made with the same settings (the same data among them) keeps its finished seeds; each seed
    # is written when done.
    previous = json.loads(args.out.read_text()) if args.out.exists() else {}
    same = all(previous.get(key) == value for key, value in settings.items())
    runs = [run for run in previous.get("runs", []) if run["seed"] in args.seeds] if same else []
    median = None
    for seed in args.seeds:
        if not any(run["seed"] == seed for run in runs):
            run = time_to_b(dataset, seed, behaviour_hv, args)
            runs.append({**run, **provenance()})
        median = median_seconds_to_b(runs, len(args.seeds))
        write_text_atomic(args.out, json.dumps({**settings, "runs": runs, "median_seconds_to_b": median}, indent=1))
    print(json.dumps({"median_seconds_to_b": median}), flush=True)


if __name__ == "__main__":
    main()
