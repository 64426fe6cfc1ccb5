"""
The Diffusion policy's 101 x 5 evaluation: its wall-clock, and whether bfloat16 or fewer candidates change the front.

For each seed: train a Diffusion PRMORL (the library's defaults; the committed cells predate them and used theta 1,
learning rate 3e-4 and policy_delay 2) for ``--steps`` gradient steps in float32, then evaluate the paper's protocol
(101 preferences x 5 episodes, full-length episodes, ``--candidates`` sampled actions per state, fixed ``w_bc`` =
``default_bc_weight``) once with float32 acting and once under bfloat16 autocast (``model.use_bf16 = True``). The
weight is fixed so that only the acting precision differs between the two fronts. Each seed is one resumable JSON
cell, ``<out>/seed<k>.json``, written after training and after each front (the trained model is kept in
``--cache``); ``--report`` prints the table over the cells. Any D4MORL-style file serves (HalfCheetah, Swimmer:
the models take the library's defaults for such data). The number of candidates changes only acting, so one
``--out`` per ``--candidates`` over the same ``--cache`` (``--reuse-models``) compares counts on the same models
and episodes; ``--report --compare DIR ...`` pairs their float32 fronts seed by seed.

Usage::

    nohup python benchmarks/diffusion_acting.py --dataset benchmarks/cache/MO-HalfCheetah-v2_1000_amateur_uniform.h5 \\
        --seeds 0 1 2 --threads 1 &
    python benchmarks/diffusion_acting.py --report
    python benchmarks/diffusion_acting.py --dataset ... --seeds 0 --threads 2 --reuse-models \\
        --out benchmarks/results/diffusion_acting/threads2        # the same models' fronts timed on 2 threads
    python benchmarks/diffusion_acting.py --dataset ... --reuse-models --precisions bf16 --out DIR   # bf16 again
    python benchmarks/diffusion_acting.py --report --out DIR --reference benchmarks/results/diffusion_acting
    python benchmarks/diffusion_acting.py --dataset ... --precisions fp32 --candidates 5 --out DIR/candidates5
    python benchmarks/diffusion_acting.py --dataset ... --precisions fp32 --candidates 50 --reuse-models \\
        --out DIR/candidates50
    python benchmarks/diffusion_acting.py --report --compare DIR/candidates50 DIR/candidates5
"""

from __future__ import annotations

import argparse
import os
import statistics
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from core import (
    DATASETS,
    RESULTS,
    CellStore,
    Timer,
    add_thread_option,
    format_value,
    front_metrics,
    made_on_other_data,
    model_kwargs,
    provenance,
)

from sb3_prmorl import PRMORL, MODataset, evaluate_pareto_front, load_dataset
from sb3_prmorl.cli import behaviour_row

PRECISIONS = ("fp32", "bf16")


def front_record(model: PRMORL, seed: int, episodes: int) -> dict[str, Any]:
    """One 101 x ``episodes`` front at the fixed default weight, with its wall-clock and env steps."""
    load = os.getloadavg()[0]
    with Timer() as timer:
        front = evaluate_pareto_front(model, n_episodes=episodes, bc_weight=model.default_bc_weight, seed=seed)
    lengths = front.episode_lengths
    return {
        "seconds": timer.seconds,
        "load_average_start": load,
        "env_steps": int(lengths.sum()) if lengths is not None else None,
        **front_metrics(front),
    }


def new_cell(seed: int, args: argparse.Namespace, dataset: MODataset, steps: int, **record: Any) -> dict[str, Any]:
    """A cell without fronts yet: the seed, data and model it evaluates, and what ran it."""
    return {
        "seed": seed, "dataset": str(args.dataset), "data_fingerprint": dataset.fingerprint(), "steps": steps,
        **record, **provenance(), "fronts": {},
    }  # fmt: skip


def run_seed(seed: int, dataset: MODataset, args: argparse.Namespace) -> None:
    """Train (or load) one seed's model and fill its missing fronts, saving the cell after each stage."""
    store, name, model_path = CellStore(args.out), f"seed{seed}", args.cache / f"seed{seed}.zip"
    cell: dict[str, Any] = store.load(name) or {}
    th.set_num_threads(args.threads)
    if cell and made_on_other_data(cell, dataset.fingerprint()):
        raise SystemExit(
            f"{store.path(name)} was made on other data than {args.dataset} (its data fingerprint differs): move it "
            "and its model away to rerun it on these data"
        )
    if cell and model_path.exists():
        model = PRMORL.load(model_path, dataset=dataset, device="cpu")
    elif args.reuse_models and model_path.exists():
        # Time the fronts again (other threads, another machine) on a model another cell trained.
        model = PRMORL.load(model_path, dataset=dataset, device="cpu")
        cell = new_cell(seed, args, dataset, model.num_timesteps, model_from=str(model_path), train_seconds=None)
    else:
        kwargs = model_kwargs("diffusion", DATASETS["halfcheetah-amateur"], args.candidates)
        with Timer() as timer:
            model = PRMORL("DiffusionPolicy", dataset=dataset, seed=seed, device="cpu", **kwargs)
            model.learn(args.steps)
        model.save(model_path)
        cell = new_cell(seed, args, dataset, args.steps, model_kwargs=kwargs, train_seconds=timer.seconds)
        store.save(name, cell)
        print(f"  seed {seed}: trained {args.steps} steps in {cell['train_seconds']:.0f} s", flush=True)
    model.n_action_candidates = args.candidates
    for precision in args.precisions:
        if precision in cell["fronts"]:
            continue
        model.use_bf16 = precision == "bf16"
        record = front_record(model, seed, args.episodes)
        cell["fronts"][precision] = {
            "threads": args.threads, "candidates": args.candidates, "episodes": args.episodes, **record
        }  # fmt: skip
        store.save(name, cell)
        print(f"  seed {seed} {precision}: Hv {record['hypervolume']:.4g} in {record['seconds']:.0f} s", flush=True)


def report(args: argparse.Namespace) -> None:
    """Print the per-seed fronts, the bf16 - fp32 differences and the seed spread, as markdown."""
    cells = [cell for cell in CellStore(args.out).cells() if "fronts" in cell]
    if args.reference is not None:
        # A cell that only re-timed bf16 on another cell's model takes that cell's float32 front.
        trained = {c["seed"]: c for c in CellStore(args.reference).cells()}
        for cell in cells:
            if "fp32" not in cell["fronts"] and "fp32" in trained.get(cell["seed"], {}).get("fronts", {}):
                cell["fronts"]["fp32"] = trained[cell["seed"]]["fronts"]["fp32"]
    cells = [c for c in cells if all(p in c["fronts"] for p in PRECISIONS)]
    if not cells:
        raise SystemExit(f"no finished cells in {args.out}")
    behaviour_hv = behaviour_row(load_dataset(cells[0]["dataset"]), np.zeros(2))[1]
    protocol = cells[0]["fronts"]["fp32"]
    print(f"B = {behaviour_hv / 1e6:.4f}e6; Hv in 1e6, fixed w_bc, 101 preferences x {protocol['episodes']} episodes, "
          f"{protocol['candidates']} candidates\n")  # fmt: skip
    print("| seed | train s | fp32 Hv | bf16 Hv | fp32 EU | bf16 EU | fp32 eval s | bf16 eval s | threads | commit |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for c in cells:
        f, b = c["fronts"]["fp32"], c["fronts"]["bf16"]
        trained = "-" if c["train_seconds"] is None else f"{c['train_seconds']:.0f}"
        print(f"| {c['seed']} | {trained} | {f['hypervolume'] / 1e6:.4f} | {b['hypervolume'] / 1e6:.4f} "
              f"| {f['expected_utility']:.1f} | {b['expected_utility']:.1f} | {f['seconds']:.0f} | {b['seconds']:.0f} "
              f"| {f['threads']} | {c['code']['commit'][:7]} |")  # fmt: skip
    if len(cells) > 1:
        for metric in ("hypervolume", "expected_utility"):
            diffs = [c["fronts"]["bf16"][metric] - c["fronts"]["fp32"][metric] for c in cells]
            spread = statistics.stdev(c["fronts"]["fp32"][metric] for c in cells)
            print(f"\n{metric}: bf16 - fp32 = {statistics.mean(diffs):.4g} ± {statistics.stdev(diffs):.3g} "
                  f"(mean ± std over seeds); fp32 seed std {spread:.4g}")  # fmt: skip


def compare_report(folders: list[Path]) -> None:
    """Print each folder's float32 front (mean ± std over the seeds all folders share) and its paired difference
    from the first folder's, as markdown."""
    fronts = [{c["seed"]: c for c in CellStore(f).cells() if "fp32" in c.get("fronts", {})} for f in folders]
    seeds = sorted(set.intersection(*(set(f) for f in fronts)))
    if not seeds:
        raise SystemExit(f"no seed has a float32 front in every one of {', '.join(map(str, folders))}")
    first = fronts[0][seeds[0]]
    behaviour_hv = behaviour_row(load_dataset(first["dataset"]), np.zeros(2))[1]

    def values(cells: dict[int, dict[str, Any]], key: str) -> list[float]:
        return [cells[s]["fronts"]["fp32"][key] for s in seeds]

    print(f"{first['dataset']}: {first['steps']} steps, seeds {seeds}; B = {behaviour_hv:.4g}; float32, fixed w_bc, "
          f"101 preferences x {first['fronts']['fp32']['episodes']} episodes; mean ± std over seeds, difference "
          f"from {folders[0]} paired by seed\n")  # fmt: skip
    print("| folder | candidates | Hv / B | EU | Hv / B difference | EU difference | eval s (median) | commit |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    hv_first, eu_first = values(fronts[0], "hypervolume"), values(fronts[0], "expected_utility")
    for folder, cells in zip(folders, fronts, strict=True):
        hv, eu = values(cells, "hypervolume"), values(cells, "expected_utility")
        hv_diff = [a - b for a, b in zip(hv, hv_first, strict=True)]
        eu_diff = [a - b for a, b in zip(eu, eu_first, strict=True)]
        candidates = {cells[s]["fronts"]["fp32"]["candidates"] for s in seeds}
        commits = {cells[s]["code"]["commit"][:7] for s in seeds}
        print(f"| {folder.name} | {', '.join(map(str, sorted(candidates)))} | {format_value(hv, behaviour_hv, 4)} | "
              f"{format_value(eu, 1, 4)} | {format_value(hv_diff, behaviour_hv, 4)} | {format_value(eu_diff, 1, 4)} | "
              f"{statistics.median(values(cells, 'seconds')):.0f} | {', '.join(sorted(commits))} |")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--dataset", type=Path, help="a HalfCheetah dataset file (benchmarks/d4morl_datasets.py)")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=10_000, help="gradient steps of training")
    parser.add_argument("--candidates", type=int, default=50, help="sampled actions per state when acting")
    parser.add_argument("--episodes", type=int, default=5, help="episodes per preference")
    add_thread_option(parser)
    parser.add_argument("--out", type=Path, default=RESULTS / "diffusion_acting")
    parser.add_argument("--cache", type=Path, default=Path("benchmarks/cache/diffusion_acting"), help="model files")
    parser.add_argument(
        "--reuse-models", action="store_true", help="evaluate the models already in --cache instead of training anew"
    )
    parser.add_argument("--precisions", nargs="+", default=list(PRECISIONS), choices=PRECISIONS)
    parser.add_argument("--reference", type=Path, help="--report: take missing float32 fronts from the cells here")
    parser.add_argument("--report", action="store_true", help="only print the table over the finished cells")
    parser.add_argument(
        "--compare", nargs="+", type=Path, metavar="DIR", help="--report: pair these folders' float32 fronts by seed"
    )
    args = parser.parse_args()
    if args.report and args.compare:
        compare_report(args.compare)
        return
    if args.report:
        report(args)
        return
    if args.dataset is None:
        parser.error("--dataset is required to run cells")
    args.out.mkdir(parents=True, exist_ok=True)
    args.cache.mkdir(parents=True, exist_ok=True)
    dataset = load_dataset(args.dataset)
    for seed in args.seeds:
        run_seed(seed, dataset, args)


if __name__ == "__main__":
    main()
