"""
Acting within the data's preferences: each learning-curve model's front with ``act_within_data_preferences`` off
and on.

Trained with theta 0, a PRMORL model's actor and critic have seen only the data's behaviour preferences; the
evaluation grid runs beyond them. This reloads the models that ``benchmarks/learning_curves.py`` kept (its
``--cache`` folder; the model of a cell is the one of its last checkpoint, with its adapted ``w_bc`` where it was
adapted) and evaluates each twice on the same episodes, as trained and acting at the nearest preference inside the
data's range. One cell per (dataset, method, seed) in ``<out>/cells``, with provenance; ``--report`` writes the
table. The EU is split into the preferences inside the data's range and those beyond it.

Usage::

    python benchmarks/acting_range.py --datasets halfcheetah-amateur swimmer-amateur --methods diffusion mse \\
        --models benchmarks/cache/learning_curves --preferences 21 --episodes 2
    python benchmarks/acting_range.py --report
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from core import (
    DATASETS,
    METHODS,
    CellStore,
    Timer,
    add_thread_option,
    format_value,
    made_on_other_data,
    provenance,
    require_clean_tree,
)
from learning_curves import grid_subset, in_behaviour_range

from sb3_prmorl import PRMORL, MODataset, evaluate_pareto_front
from sb3_prmorl._io import write_text_atomic


def run_cell(
    dataset_name: str, dataset: MODataset, method: str, seed: int, args: argparse.Namespace, store: CellStore
) -> None:
    """Evaluate one model as trained and acting within the data's preferences."""
    name = f"{dataset_name}_{method}_s{seed}"
    fingerprint = dataset.fingerprint()
    stored = store.load(name)
    if stored is not None:
        if made_on_other_data(stored, fingerprint):
            print(f"  {name}: kept, but made on other data than these (its data fingerprint differs)", flush=True)
        return
    model_path = args.models / f"{name}.zip"
    if not model_path.is_file():
        print(f"  {name}: no model {model_path}, skipped", flush=True)
        return
    data = DATASETS[dataset_name]
    model = PRMORL.load(model_path, dataset=dataset, device="cpu")
    if model.policy_class.__name__ == "DiffusionPolicy":
        model.n_action_candidates = args.diffusion_candidates
    preferences = grid_subset(model.n_objectives, args.preferences)
    inside = in_behaviour_range(dataset)(preferences)
    cell: dict[str, Any] = {
        "cell": name, "dataset": dataset_name, "method": method, "seed": seed, "model": str(model_path),
        "model_steps": model.num_timesteps, "adapted": model.bc_weights is not None, "data_fingerprint": fingerprint,
        **provenance(),
        "protocol": {"n_preferences": len(preferences), "n_episodes": args.episodes, "seed": seed,
                     "n_action_candidates": getattr(model.policy, "n_action_candidates", None)},
        "data_preference_range": model.data_preference_range,
    }  # fmt: skip
    for variant, within in (("as_trained", False), ("within_data", True)):
        model.act_within_data_preferences = within
        with Timer() as timer:
            result = evaluate_pareto_front(model, data.env_id, preferences, n_episodes=args.episodes, seed=seed)
        utility = (preferences * result.mean_returns).sum(axis=1)
        cell[variant] = {
            "hypervolume": result.hypervolume, "expected_utility": result.expected_utility,
            "eu_inside_range": float(utility[inside].mean()),
            "eu_beyond_range": float(utility[~inside].mean()) if (~inside).any() else None,
            "mean_returns": np.asarray(result.mean_returns).round(3).tolist(), "seconds": timer.seconds,
        }  # fmt: skip
        print(f"  {name} {variant}: Hv {result.hypervolume:.4g}, EU {result.expected_utility:.5g}", flush=True)
    store.save(name, cell)


def report(args: argparse.Namespace) -> None:
    """The table over the cells: mean ± std over seeds of each variant's Hv and EU."""
    cells = CellStore(args.out / "cells").cells()
    lines = [
        "# Acting within the data's preferences",
        "",
        "Made by `benchmarks/acting_range.py` from `acting_range/cells/` (each records its command, commit, model and "
        "protocol). Each learning-curve model (its last checkpoint) evaluated twice on the same episodes: as trained, "
        "and with `act_within_data_preferences=True`. EU beyond: over the evaluation preferences outside the data's "
        "range of behaviour preferences. Mean ± std over seeds (n).",
        "",
        "| dataset | method | protocol | Hv as trained | Hv within | EU as trained | EU within | EU beyond, as "
        "trained | EU beyond, within |",
        "| --- " * 9 + "|",
    ]
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for cell in cells:
        groups.setdefault((cell["dataset"], cell["method"]), []).append(cell)
    for (dataset, method), group in sorted(groups.items()):
        unit = DATASETS[dataset].hv_unit
        protocol = group[0]["protocol"]
        row = [dataset, METHODS[method].label, f"{protocol['n_preferences']} x {protocol['n_episodes']}"]
        for key, scale in (("hypervolume", unit), ("expected_utility", 1.0), ("eu_beyond_range", 1.0)):
            for variant in ("as_trained", "within_data"):
                values = [c[variant][key] for c in group if c[variant][key] is not None]
                row.append(f"{format_value(values, scale, 4)} (n={len(values)})")
        lines.append("| " + " | ".join(row) + " |")
    write_text_atomic(args.out / "acting_range.md", "\n".join(lines) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--datasets", nargs="+", default=["halfcheetah-amateur", "swimmer-amateur"], choices=DATASETS)
    parser.add_argument("--methods", nargs="+", default=["diffusion", "mse"], choices=list(METHODS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--models", type=Path, default=Path("benchmarks/cache/learning_curves"))
    parser.add_argument("--preferences", type=int, help="evenly spaced preferences of the grid (default: all 101)")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--diffusion-candidates", type=int, default=50)
    parser.add_argument("--cache-data", type=Path, default=Path("benchmarks/cache"))
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/acting_range"))
    parser.add_argument("--allow-dirty", action="store_true")
    parser.add_argument("--report", action="store_true")
    add_thread_option(parser)
    args = parser.parse_args()
    if not args.report:
        require_clean_tree(args.allow_dirty)
        th.set_num_threads(args.threads)
        store = CellStore(args.out / "cells")
        for name in args.datasets:
            dataset = DATASETS[name].load(args.cache_data)
            for method in args.methods:
                for seed in args.seeds:
                    run_cell(name, dataset, method, seed, args, store)
    report(args)


if __name__ == "__main__":
    main()
