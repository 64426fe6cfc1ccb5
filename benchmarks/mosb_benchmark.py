"""
MOSB-style benchmark: PRMORL and the baselines on single-preference data (one SAC agent trained on the scalar
reward), as the paper's Table 2, with the dataset's own front as column D.

For each env, :func:`sb3_prmorl.data.collect_mosb_datasets` trains SAC for ``--sac-steps`` on the scalar reward
and writes the chosen kinds (``medium``, ``medium-replay``, ``medium-expert``) in the D4RL layout to
``--cache`` (``<env>_<kind>.hdf5``; an existing file is reused); the benchmark reads them back with the D4RL
converter (:func:`sb3_prmorl.data.load_d4rl`), which recomputes the two objectives ``vx + 1`` and
``5 - sum(a^2)``. Cells (dataset x method x seed), their files, resumption, Ray and the table work as in
``benchmarks/d4morl_benchmark.py``, whose machinery this script reuses. PRMORL uses SPEC's single-preference
settings: theta 1 and eta 0.01 (HalfCheetah), 0.5 (Hopper), 0.5 (Walker2d).

Usage::

    nice python benchmarks/mosb_benchmark.py                                  # the small default budget
    python benchmarks/mosb_benchmark.py --envs MOSB-HalfCheetah-v5 MOSB-Hopper-v5 --kinds medium medium-replay \\
        medium-expert --sac-steps 200000 --n-steps 1000000 --steps 1000000 --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from core import DATASETS, model_kwargs
from d4morl_benchmark import (
    METHODS,
    add_common_arguments,
    build_specs,
    code_version,
    common_budget,
    load_results,
    run_cells,
    table_document,
)

from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.data import MODataset, load_d4rl
from sb3_prmorl.data.mosb import MOSB_KINDS, SACRecipe, collect_mosb_datasets
from sb3_prmorl.paper import MOSB_BC_SCALE

#: The small default budget (about 15 minutes here for HalfCheetah medium).
DEFAULT_STEPS = 1000
DEFAULT_SAC_STEPS = 5_000
DEFAULT_DATA_STEPS = 20_000
DEFAULT_METHODS = ("bcp", "mocql", "morvs", "mse")
#: MO-CQL trains at about 1 step/s here (30 sampled actions per state in its penalty).
DEFAULT_METHOD_STEPS = {"mocql": 200}


def mosb_model_kwargs(method: str, env_id: str, diffusion_candidates: int) -> dict[str, Any]:
    """The core's settings for the method on this env's single-preference data (PRMORL: theta 1, the paper's eta)."""
    data = next(data for data in DATASETS.values() if data.is_mosb and data.env_id == env_id)
    return model_kwargs(method, data, diffusion_candidates)


def load_mosb_datasets(args: argparse.Namespace) -> dict[str, MODataset]:
    """Collect the missing files (one SAC agent per env for all its kinds) and read every file back."""
    datasets = {}
    for env_id in args.envs:
        paths = {kind: args.cache / f"{env_id}_{kind}.hdf5" for kind in args.kinds}
        missing = tuple(kind for kind, path in paths.items() if not path.is_file())
        if missing:
            print(f"collecting {env_id} {', '.join(missing)} (SAC {args.sac_steps} steps) ...", flush=True)
            started = time.perf_counter()
            recipe = SACRecipe(train_timesteps=args.sac_steps, n_steps=args.n_steps, seed=0)
            collect_mosb_datasets(env_id, args.cache, missing, recipe)
            print(f"collected in {time.perf_counter() - started:.0f} s", flush=True)
        for kind, path in paths.items():
            datasets[f"{env_id}_{kind}"] = load_d4rl(path)
    return datasets


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--envs", nargs="+", choices=list(MOSB_BC_SCALE), default=["MOSB-HalfCheetah-v5"])
    parser.add_argument("--kinds", nargs="+", choices=list(MOSB_KINDS), default=["medium"])
    parser.add_argument("--methods", nargs="+", choices=list(METHODS), default=list(DEFAULT_METHODS))
    parser.add_argument("--sac-steps", type=int, default=DEFAULT_SAC_STEPS, help="SAC steps to the medium policy")
    parser.add_argument("--n-steps", type=int, default=DEFAULT_DATA_STEPS, help="transitions per rolled-out policy")
    parser.add_argument("--cache", type=Path, default=Path("benchmarks/cache"), help="dataset cache folder")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/mosb"), help="cell files and plots")
    parser.add_argument("--table", type=Path, default=Path("benchmarks/results/mosb_table.md"))
    add_common_arguments(parser, steps=DEFAULT_STEPS, n_trajectories=0, method_steps=DEFAULT_METHOD_STEPS)
    args = parser.parse_args()

    command = shlex.join(["python", *sys.argv])
    budget = common_budget(args, n_trajectories="all", sac_steps=args.sac_steps, n_steps=args.n_steps)
    datasets = load_mosb_datasets(args)
    env_ids = {name: dataset.env_id or name.split("_", 1)[0] for name, dataset in datasets.items()}
    specs = build_specs(
        args,
        [(name, env_ids[name], f"sac{args.sac_steps}_data{args.n_steps}") for name in datasets],
        lambda name, method: mosb_model_kwargs(method, env_ids[name], args.diffusion_candidates),
        {"command": command, "budget": budget, "benchmark": "mosb", "code": code_version()},
    )
    started = time.perf_counter()

    def write_table() -> None:
        results = load_results(args.out, specs)
        rows = [(name, name.replace("_", " "), dataset, 1e6) for name, dataset in datasets.items()]
        sizes = ", ".join(f"{name}: {d.n_trajectories} trajectories, {d.n_transitions} transitions"
                          for name, d in datasets.items())  # fmt: skip
        lines = table_document(
            "# MOSB-style benchmark (the paper's Table 2)",
            budget,
            specs,
            args.out,
            results,
            rows,
            args.methods,
            [
                f"Data: SAC trained {args.sac_steps:,} steps on the scalar reward, {args.n_steps:,} transitions "
                f"rolled out per policy ({sizes}), written in the D4RL layout and read back with "
                "`sb3_prmorl.data.load_d4rl`; D4RL's own files come from agents of about 1e6 steps.",
                "",
                "Hv in units of 1e6, reference point 0, objectives `vx + 1` and `5 - sum(a^2)` per step of "
                "1000-step episodes. D is the dataset's own non-dominated trajectory returns: single-preference "
                "data cover one corner of the front, and the methods must reach the rest from it. PRMORL: theta 1, "
                f"eta {', '.join(f'{e} {MOSB_BC_SCALE[e]}' for e in args.envs)}.",
            ],
            [
                "The paper's Table 2 trains 1e6 gradient steps on D4RL's medium, medium-replay and medium-expert "
                "files. At this budget (a SAC agent of a few thousand steps, about a thousand gradient steps) the "
                "table shows that the single-preference pipeline runs end to end; it does not reproduce the "
                "paper's numbers. Read the Hv against the point of a policy that stands still: `vx + 1 = 1` and "
                "`5 - sum(a^2) = 5` per step, (1 x 1000) x (5 x 1000) = 5e6; a front near 5.0 with a sparsity "
                "near 0 is that point, and an early SAC agent's data (D) lie below it because its running costs "
                "energy and earns little speed.",
            ],
            behaviour_label="D",
        )
        write_text_atomic(args.table, "\n".join(lines))

    if not args.table_only:
        run_cells(specs, datasets, args.out, write_table, args.ray)
    write_table()
    print(f"wrote {args.table} ({time.perf_counter() - started:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
