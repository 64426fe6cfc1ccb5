"""
Regenerate D4MORL-style datasets with the PGMORL policies and compare their behaviour fronts with the paper's.

For each env and quality it collects ``--n`` trajectories with :func:`sb3_prmorl.data.collect_d4morl`
(seed 0), saves them to ``benchmarks/cache/<env>_<n>_<quality>_uniform.h5`` for others to reuse, and
reports the hypervolume (reference point 0) of the non-dominated trajectory returns ("B") beside the paper's
Table 1. It also times one collection of ``--timing-n`` HalfCheetah amateur trajectories.

Usage::

    nice python benchmarks/d4morl_datasets.py --pgmorl /work/shared/pgmorl [--n 2000] [--timing-n 1000]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

from core import RESULTS, Timer

from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.data.collect import collect_d4morl
from sb3_prmorl.data.hdf5 import save_dataset
from sb3_prmorl.metrics import hypervolume

#: Paper Table 1, column B (behaviour front hypervolume).
PAPER_B = {
    ("MO-HalfCheetah-v2", "amateur"): 5.68e6,
    ("MO-HalfCheetah-v2", "expert"): 5.79e6,
    ("MO-Swimmer-v2", "amateur"): 2.11e4,
    ("MO-Swimmer-v2", "expert"): 3.25e4,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--pgmorl", type=Path, required=True, help="folder holding HalfCheetah-v2/ and Swimmer-v2/")
    parser.add_argument("--n", type=int, default=2000, help="trajectories per dataset")
    parser.add_argument("--timing-n", type=int, default=1000, help="trajectories of the timed collection (0: skip)")
    parser.add_argument("--cache", type=Path, default=Path("benchmarks/cache"))
    parser.add_argument("--out", type=Path, default=RESULTS / "reference_checks" / "datasets.md")
    args = parser.parse_args()

    lines = [
        "# D4MORL-style datasets regenerated from the PGMORL policies",
        "",
        f"Command: `{' '.join(['python', *sys.argv])}`",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs (shared), "
        f"Python {platform.python_version()}. Seed 0, PEDA's uniform preferences, 500-step episodes.",
        "",
    ]
    if args.timing_n > 0:
        with Timer() as timer:
            timed = collect_d4morl(
                "MO-HalfCheetah-v2", args.pgmorl / "HalfCheetah-v2", args.timing_n, quality="amateur"
            )
        seconds = timer.seconds
        lines += [
            f"Collecting {args.timing_n} MO-HalfCheetah-v2 amateur trajectories ({timed.n_transitions} transitions, "
            f"policy loading included) took {seconds:.1f} s ({timed.n_transitions / seconds:,.0f} env steps/s).",
            "",
        ]
        print(lines[-2], flush=True)

    lines += [
        "| dataset | trajectories | transitions | front size | B (Hv, ref 0) | paper B | ratio | collect s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for env_id, folder in (("MO-HalfCheetah-v2", "HalfCheetah-v2"), ("MO-Swimmer-v2", "Swimmer-v2")):
        for quality in ("amateur", "expert"):
            with Timer() as timer:
                dataset = collect_d4morl(env_id, args.pgmorl / folder, args.n, quality=quality)
            seconds = timer.seconds
            path = save_dataset(dataset, args.cache / f"{env_id}_{args.n}_{quality}_uniform.h5")
            front = dataset.behaviour_front()
            value = hypervolume(front, [0.0] * dataset.n_objectives)
            paper = PAPER_B[(env_id, quality)]
            lines.append(
                f"| {env_id} {quality} | {dataset.n_trajectories} | {dataset.n_transitions} | {len(front)} | "
                f"{value:.4g} | {paper:.3g} | {value / paper:.3f} | {seconds:.0f} |"
            )
            print(lines[-1], f"-> {path}", flush=True)
    lines += [
        "",
        "B is the hypervolume of the non-dominated trajectory returns against the origin. The paper's B comes "
        "from D4MORL's 50,000-trajectory files; these sets are smaller, so their fronts can only be sparser.",
        "",
    ]
    write_text_atomic(args.out, "\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
