"""How close weight adaptation gets to a known optimum, over many seeds (a stochastic check, not a unit test).

On the toy task ``ToyMO-v0`` (:mod:`sb3_prmorl.toy`) the utility ``w . R`` of ``PeakedModel`` peaks at
``w_bc* = 0.3 + 0.5 w_0``, with reset noise on the returns. For each seed the gradient method (Algorithm 2,
with and without its ratio clip) starts at ``w_bc = 0.55`` and the oracle scans its 20-point grid; reported are
the mean and worst absolute error ``|w_bc - w_bc*|`` over 11 preferences, for several iteration budgets,
against the error at the start.

    python benchmarks/adaptation_toy.py                  # 20 seeds, N = 1, 3, 10
    python benchmarks/adaptation_toy.py --seeds 5 --iterations 3
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np
from core import RESULTS, provenance

from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.adaptation import adapt_bc_weights
from sb3_prmorl.toy import TOY_ENV_ID, PeakedModel, peak_bc_weight

START = 0.55


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--iterations", type=int, nargs="+", default=[1, 3, 10])
    parser.add_argument("--trajectories", type=int, default=10)
    parser.add_argument("--out", type=Path, default=RESULTS / "toy_checks" / "adaptation_toy.json")
    args = parser.parse_args()

    prefs = np.stack([np.linspace(0, 1, 11), 1 - np.linspace(0, 1, 11)], axis=1)
    peaks = peak_bc_weight(prefs)
    report: dict = {
        "start": START,
        "start_mean_error": float(np.abs(START - peaks).mean()),
        "n_preferences": len(prefs),
        "n_trajectories": args.trajectories,
        "seeds": args.seeds,
        "gradient": {},
        "gradient_unclipped": {},
        **provenance(),
    }
    print(f"start: mean |w_bc - w_bc*| = {report['start_mean_error']:.3f}")
    for key, ratio_clip in (("gradient", 0.2), ("gradient_unclipped", None)):
        for n_iterations in args.iterations:
            errors = []
            for seed in range(args.seeds):
                table = adapt_bc_weights(
                    PeakedModel(),
                    TOY_ENV_ID,
                    prefs,
                    n_iterations=n_iterations,
                    n_trajectories=args.trajectories,
                    init_mean=START,
                    seed=seed,
                    ratio_clip=ratio_clip,
                )
                errors.append(np.abs(table.weights - peaks))
            errors = np.array(errors)
            row = {
                "mean_error": float(errors.mean()),
                "median_seed_mean_error": float(statistics.median(errors.mean(axis=1))),
                "worst_error": float(errors.max()),
                "fraction_closer_than_start": float((errors < np.abs(START - peaks)).mean()),
            }
            report[key][str(n_iterations)] = row
            print(
                f"{key} (ratio_clip={ratio_clip}) N={n_iterations:>2}: mean error {row['mean_error']:.3f}, "
                f"worst {row['worst_error']:.3f}, closer than start {100 * row['fraction_closer_than_start']:.0f}%"
            )
    oracle = [
        np.abs(adapt_bc_weights(PeakedModel(), TOY_ENV_ID, prefs, method="oracle", seed=seed).weights - peaks)
        for seed in range(args.seeds)
    ]
    report["oracle"] = {"mean_error": float(np.mean(oracle)), "worst_error": float(np.max(oracle))}
    print(f"oracle (20 points, 5 episodes): mean error {np.mean(oracle):.3f}, worst {np.max(oracle):.3f}")
    write_text_atomic(args.out, json.dumps(report, indent=1))
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
