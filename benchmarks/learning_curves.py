"""
Learning curves: each method's Pareto front (Hv, Sp, EU) at checkpoints of one training run, over seeds.

The benchmark's main output. A cell is one (dataset, method, seed): it trains to each of ``--checkpoints``
gradient steps in turn and evaluates there with the paper's protocol (101 preferences x 5 episodes, hypervolume
against the origin). PRMORL is evaluated with its fixed ``default_bc_weight`` and after Regularization Weight
Adaptation (Algorithm 2, N = 3 iterations of K = 10 trajectories); the baselines once.

Cheaper intermediate checkpoints: adapting at all 101 preferences costs 3,030 episodes, more than the training
between two early checkpoints, so intermediate checkpoints adapt at ``--intermediate-adapt-preferences`` evenly
spaced preferences and act at the others with the interpolated weight (``model.predict`` does that); the last
checkpoint adapts at all 101. Diffusion acts with ``--diffusion-candidates`` candidates at intermediate
checkpoints and ``--diffusion-final-candidates`` at the last. Each checkpoint records the protocol it used.

Cells are JSON files, ``<out>/cells/<dataset>_<method>_s<seed>.json``, written atomically after every
checkpoint together with the model (``<cache>/<cell>.zip``), so an interrupted run resumes at its last
checkpoint (the sampling generator then restarts from the seed, which the cell records as ``resumed_at``).
A cell records the commit it ran on and refuses to run on a library tree with uncommitted changes unless
``--allow-dirty`` is given (then the cell says so). ``--report`` rebuilds the markdown summary, the plots (Hv
against gradient steps and against training wall-clock, mean and std over seeds, with B and the paper's value)
and ``d4morl_table.md`` (each cell at the largest budget all its seeds reached) from the cells alone.

A dataset name may carry a preference-gap variant (``halfcheetah-amateur-gapped``, ``...-narrow``;
:func:`sb3_prmorl.data.preference_gap_variant`): its report adds the EU over the evaluation preferences inside the
gaps and outside them. ``--preferences N`` and ``--no-adapt`` make a cheaper screening protocol (N evenly spaced
preferences of the grid; the fixed-w_bc front only); give such cells their own ``--out`` and ``--table``.

Usage::

    nohup python benchmarks/learning_curves.py --pgmorl /work/shared/pgmorl --datasets halfcheetah-amateur \\
        --methods mse bcp --seeds 0 1 2 &                          # fills cells; rerun to resume
    python benchmarks/learning_curves.py --report                  # summary, plots and table from the cells
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from d4morl_benchmark import (
    DATASETS,
    HV_UNITS,
    PAPER_HV,
    code_version,
    d4morl_model_kwargs,
    format_value,
    front_metrics,
    load_d4morl_dataset,
    machine_info,
)

from sb3_prmorl import PRMORL
from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.baselines import BCP, MORvS
from sb3_prmorl.cli import behaviour_row
from sb3_prmorl.data import PREFERENCE_GAP_VARIANTS, MODataset, in_preference_gaps, preference_gap_variant
from sb3_prmorl.evaluation import evaluate_pareto_front
from sb3_prmorl.preferences import evaluation_preferences

#: Method name -> (label, model class, policy, constructor arguments beyond the library's defaults).
METHODS: dict[str, tuple[str, type, str, dict[str, Any]]] = {
    "mse": ("PRMORL MSE", PRMORL, "MSEPolicy", {}),
    "mse-paper": ("PRMORL MSE, paper settings", PRMORL, "MSEPolicy", {}),
    # policy_delay 2 was MSE's default when these three were measured.
    "mse-delay2": ("PRMORL MSE, policy_delay 2 (the paper's)", PRMORL, "MSEPolicy", {"policy_delay": 2}),
    "mse-eta10": ("PRMORL MSE, eta 10, policy_delay 2", PRMORL, "MSEPolicy", {"bc_scale": 10.0, "policy_delay": 2}),
    "mse-bf16": ("PRMORL MSE, bf16, policy_delay 2", PRMORL, "MSEPolicy", {"use_bf16": True, "policy_delay": 2}),
    "cvae": ("PRMORL CVAE", PRMORL, "CVAEPolicy", {}),
    "cvae-paper": ("PRMORL CVAE, paper settings", PRMORL, "CVAEPolicy", {}),
    "diffusion": ("PRMORL Diffusion", PRMORL, "DiffusionPolicy", {}),
    "diffusion-paper": ("PRMORL Diffusion, paper settings", PRMORL, "DiffusionPolicy", {}),
    "diffusion-theta0": ("PRMORL Diffusion, theta 0", PRMORL, "DiffusionPolicy", {"theta": 0.0}),
    "diffusion-theta0-delay1": (
        "PRMORL Diffusion, theta 0, policy_delay 1",
        PRMORL,
        "DiffusionPolicy",
        {"theta": 0.0, "policy_delay": 1},
    ),
    "diffusion-theta0-lr1e-3": (
        "PRMORL Diffusion, theta 0, learning rate 1e-3",
        PRMORL,
        "DiffusionPolicy",
        {"theta": 0.0, "learning_rate": 1e-3},
    ),
    "diffusion-theta0-delay1-lr1e-3": (
        "PRMORL Diffusion, theta 0, policy_delay 1, learning rate 1e-3",
        PRMORL,
        "DiffusionPolicy",
        {"theta": 0.0, "policy_delay": 1, "learning_rate": 1e-3},
    ),
    "diffusion-theta0-fp32": (
        "PRMORL Diffusion, theta 0, float32",
        PRMORL,
        "DiffusionPolicy",
        {"theta": 0.0, "use_bf16": False},
    ),
    "bcp": ("BC(P)", BCP, "MlpPolicy", {}),
    "morvs": ("MORvS(P)", MORvS, "MlpPolicy", {}),
}
#: Each method's method in ``d4morl_benchmark`` (its paper column): variants map to their base.
BASE_METHOD = {method: method.split("-")[0] for method in METHODS}
DEFAULT_CHECKPOINTS = (2_500, 5_000, 10_000, 20_000)
#: Dataset names: the D4MORL-style sets, and each with a preference-gap variant (``halfcheetah-amateur-gapped``, ...).
DATASET_NAMES = [*DATASETS, *(f"{name}-{variant}" for name in DATASETS for variant in PREFERENCE_GAP_VARIANTS)]


def base_dataset(name: str) -> str:
    """The D4MORL-style set a dataset name is made from (itself when it has no gap variant)."""
    return next(base for base in DATASETS if name == base or name.startswith(f"{base}-"))


def load_named_dataset(name: str, args: argparse.Namespace) -> MODataset:
    """A dataset by name: the cached D4MORL-style set, filtered by its preference-gap variant if it has one."""
    base = base_dataset(name)
    env_id, folder, quality = DATASETS[base]
    dataset = load_d4morl_dataset(env_id, folder, quality, args.n_trajectories, args.pgmorl, args.cache_data)
    return dataset if name == base else preference_gap_variant(dataset, name.removeprefix(f"{base}-"))


def model_kwargs(method: str, quality: str, diffusion_candidates: int) -> dict[str, Any]:
    """
    The library's defaults of the base method (the paper's settings for a ``-paper`` variant; see
    :func:`d4morl_model_kwargs`), overridden by the variant's own.
    """
    paper = method.endswith("-paper")
    return {**d4morl_model_kwargs(BASE_METHOD[method], quality, diffusion_candidates, paper), **METHODS[method][3]}


def grid_subset(n_objectives: int, n_preferences: int | None) -> np.ndarray:
    """The evaluation grid, or ``n_preferences`` evenly spaced points of it (a cheaper screening protocol)."""
    preferences = evaluation_preferences(n_objectives)
    if n_preferences is None or n_preferences >= len(preferences):
        return preferences
    return preferences[np.linspace(0, len(preferences) - 1, n_preferences).round().astype(int)]


def evaluate_checkpoint(
    model: Any, env_id: str, seed: int, final: bool, args: argparse.Namespace
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The fronts of one checkpoint (``fixed`` and ``adapted`` for PRMORL, ``front`` otherwise) and the protocol."""
    preferences = grid_subset(model.n_objectives, args.preferences)
    protocol: dict[str, Any] = {"n_preferences": len(preferences), "n_episodes": args.episodes, "seed": seed}
    fronts: dict[str, Any] = {}

    def front(**kwargs: Any) -> dict[str, Any]:
        begin = time.perf_counter()
        result = evaluate_pareto_front(model, env_id, preferences, n_episodes=args.episodes, seed=seed, **kwargs)
        return {**front_metrics(result), "seconds": time.perf_counter() - begin}

    if not isinstance(model, PRMORL):
        fronts["front"] = front()
        return fronts, protocol
    if model.policy_class.__name__ == "DiffusionPolicy":
        model.policy.n_action_candidates = args.diffusion_final_candidates if final else args.diffusion_candidates
        protocol["n_action_candidates"] = model.policy.n_action_candidates
    fronts["fixed"] = front(bc_weight=model.default_bc_weight)
    if args.no_adapt:
        return fronts, protocol
    adapt_at = preferences
    if not final and args.intermediate_adapt_preferences < len(preferences):
        adapt_at = preferences[np.linspace(0, len(preferences) - 1, args.intermediate_adapt_preferences).round()
                               .astype(int)]  # fmt: skip
    begin = time.perf_counter()
    model.bc_weights = None  # adapt afresh: an earlier checkpoint's weights belong to another policy
    model.adapt_weight(env_id, adapt_at, seed=seed + 1)
    protocol.update(adapt_preferences=len(adapt_at), adapt_seconds=time.perf_counter() - begin)
    fronts["adapted"] = front()
    fronts["adapted"]["bc_weights"] = model.bc_weights_for(preferences).round(4).tolist()
    return fronts, protocol


def run_cell(
    name: str, dataset_name: str, method: str, seed: int, dataset: MODataset, args: argparse.Namespace
) -> None:
    """Train one cell checkpoint by checkpoint, writing its JSON (and model) after each."""
    env_id, _, quality = DATASETS[base_dataset(dataset_name)]
    path, model_path = args.out / "cells" / f"{name}.json", args.cache / f"{name}.zip"
    label, model_class, policy, _ = METHODS[method]
    kwargs = model_kwargs(method, quality, args.diffusion_candidates)
    cell: dict[str, Any] = json.loads(path.read_text()) if path.exists() else {}
    done = [c["step"] for c in cell.get("checkpoints", [])]
    todo = [step for step in args.checkpoints if step not in done and step > max(done, default=0)]
    if not todo:
        return
    if done and not model_path.exists():
        raise SystemExit(f"{path} has checkpoints but its model {model_path} is gone: delete the cell to rerun it")
    th.set_num_threads(args.threads)
    if done:
        model = model_class.load(model_path, dataset=dataset, device="cpu")
        cell.setdefault("resumed_at", []).append(max(done))
    else:
        model = model_class(policy, dataset=dataset, seed=seed, device="cpu", **kwargs)
        cell = {
            "cell": name, "dataset": dataset_name, "method": method, "label": label, "seed": seed,
            "policy": policy, "model_kwargs": kwargs, "n_trajectories": dataset.n_trajectories,
            "env_id": env_id, "code": code_version(), "machine": machine_info(),
            "command": shlex.join(["python", *sys.argv]), "checkpoints": [], "train_seconds": 0.0,
        }  # fmt: skip
        if cell["code"]["library_changes"]:
            cell["code"]["allowed_dirty"] = True
    for step in todo:
        begin, load = time.perf_counter(), os.getloadavg()[0]
        model.learn(step - model.num_timesteps, reset_num_timesteps=False)
        cell["train_seconds"] += time.perf_counter() - begin
        final = step == max(args.checkpoints)
        fronts, protocol = evaluate_checkpoint(model, env_id, seed, final, args)
        cell["checkpoints"].append(
            {"step": step, "train_seconds": cell["train_seconds"], "load_average": load, "final_protocol": final,
             "protocol": protocol, **fronts, "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        )  # fmt: skip
        model.save(model_path)
        write_text_atomic(path, json.dumps(cell, indent=1))
        summary = ", ".join(f"{variant} Hv {front['hypervolume']:.4g}" for variant, front in fronts.items())
        print(f"  {name} @ {step}: {summary} (train {cell['train_seconds']:.0f} s)", flush=True)


# --- report ---------------------------------------------------------------------------------------------------


def load_cells(out: Path) -> list[dict[str, Any]]:
    """Every cell JSON in ``out/cells``."""
    return [json.loads(path.read_text()) for path in sorted((out / "cells").glob("*.json"))]


def main_variant(cell: dict[str, Any]) -> str:
    """The front a method is ranked by: PRMORL's adapted one (else its fixed one), a baseline's only one."""
    first = cell["checkpoints"][0]
    return next(variant for variant in ("adapted", "front", "fixed") if variant in first)


def curves(cells: list[dict[str, Any]], variant: str | None = None) -> dict[tuple[str, str], dict[int, list]]:
    """(dataset, method) -> step -> [(hv, sp, eu, train_seconds) per seed]."""
    table: dict[tuple[str, str], dict[int, list]] = {}
    for cell in cells:
        key = variant or main_variant(cell)
        for point in cell["checkpoints"]:
            if key in point:
                front = point[key]
                row = (front["hypervolume"], front["sparsity"], front["expected_utility"], point["train_seconds"])
                table.setdefault((cell["dataset"], cell["method"]), {}).setdefault(point["step"], []).append(row)
    return table


def mean_std(values: Sequence[float], unit: float = 1.0, digits: int = 3) -> str:
    """:func:`format_value` with the number of seeds."""
    return f"{format_value(values, unit, digits)} (n={len(values)})"


def report(args: argparse.Namespace) -> None:
    """Write the summary markdown, the plots and ``d4morl_table.md`` from the cells."""
    cells = load_cells(args.out)
    datasets = sorted({cell["dataset"] for cell in cells})
    behaviour = {name: behaviour_hv(name, args) for name in datasets}
    lines = [
        "# Learning curves (regenerated D4MORL-style data)",
        "",
        "Made by `benchmarks/learning_curves.py` from the cells in `learning_curves/cells/` (each records its "
        "command, commit, machine and per-checkpoint protocol). Hv in the paper's units (HalfCheetah 1e6, Swimmer "
        "1e4), mean ± std over seeds (n = seeds). PRMORL: adapted w_bc (Algorithm 2) unless the column says fixed; "
        "intermediate checkpoints adapt at fewer preferences (see the module docstring); the last checkpoint uses "
        "the full protocol. Train s: training wall-clock to that checkpoint (evaluation excluded), mean over seeds.",
        "",
        "Commits: "
        + ", ".join(
            sorted({c["code"]["commit"][:8] + (" (dirty)" if c["code"]["library_changes"] else "") for c in cells})
        )
        + ".",  # fmt: skip
        "",
    ]
    for name in datasets:
        unit = HV_UNITS[DATASETS[base_dataset(name)][0]]
        paper_b = PAPER_HV[base_dataset(name)]["B"]
        lines += [f"## {name}", "", f"B = {behaviour[name] / unit:.3g}, paper's B (full data) = {paper_b}.", ""]
        # EU differences between methods are a fraction of a percent: give it more digits.
        for metric, index, digits in (("Hv", 0, 3), ("EU", 2, 5), ("Sp", 1, 3)):
            lines += [
                f"### {metric}",
                "",
                "| method | step | value | train s | paper Hv |",
                "| --- | --- | --- | --- | --- |",
            ]
            for variant in (None, "fixed"):
                for (dataset, method), points in sorted(curves(cells, variant).items()):
                    if dataset != name or (variant == "fixed" and METHODS[method][1] is not PRMORL):
                        continue
                    label = METHODS[method][0] + (" (w_bc fixed 0.5)" if variant else "")
                    for step, rows in sorted(points.items()):
                        values = [row[index] for row in rows]
                        seconds = np.mean([row[3] for row in rows])
                        paper = PAPER_HV[base_dataset(name)][BASE_METHOD[method]] if index == 0 else "-"
                        value = mean_std(values, unit if index == 0 else 1.0, digits)
                        lines.append(f"| {label} | {step} | {value} | {seconds:.0f} | {paper} |")
            lines.append("")
        if name != base_dataset(name):
            lines += gap_utility_lines(name, cells, load_named_dataset(name, args).metadata)
    write_text_atomic(args.out / "learning_curves.md", "\n".join(lines) + "\n")
    write_d4morl_table(cells, behaviour, args)
    plot(cells, behaviour, args)


def gap_utility_lines(name: str, cells: list[dict[str, Any]], metadata: dict[str, Any]) -> list[str]:
    """
    EU (mean of ``w . R(w)``) over the evaluation preferences inside the dataset's preference gaps and over those
    outside, per method at its last checkpoint, mean ± std over seeds.
    """
    rows: dict[str, dict[str, list[float]]] = {}
    for cell in cells:
        if cell["dataset"] != name:
            continue
        point, variant = cell["checkpoints"][-1], main_variant(cell)
        returns = np.asarray(point[variant]["mean_returns"])
        preferences = grid_subset(returns.shape[1], point["protocol"]["n_preferences"])
        utility, gap = (preferences * returns).sum(axis=1), in_preference_gaps(preferences, metadata)
        label = f"{METHODS[cell['method']][0]} ({variant}, step {point['step']})"
        for where, mask in (("inside", gap), ("outside", ~gap)):
            rows.setdefault(label, {}).setdefault(where, []).append(float(utility[mask].mean()))
    lines = [
        "### EU inside and outside the preference gaps",
        "",
        "| method | inside | outside |",
        "| --- | --- | --- |",
    ]
    lines += [f"| {label} | {format_value(v['inside'], 1, 5)} | {format_value(v['outside'], 1, 5)} |"
              for label, v in sorted(rows.items())]  # fmt: skip
    return [*lines, ""]


def behaviour_hv(name: str, args: argparse.Namespace) -> float:
    dataset = load_named_dataset(name, args)
    return behaviour_row(dataset, np.zeros(dataset.n_objectives))[1]


def column_label(method: str, cells: list[dict[str, Any]]) -> str:
    """A method's label, marked where its cells have only the fixed-w_bc front."""
    fixed_only = all(main_variant(c) == "fixed" for c in cells if c["method"] == method)
    return METHODS[method][0] + (" (fixed w_bc 0.5)" if fixed_only else "")


def write_d4morl_table(cells: list[dict[str, Any]], behaviour: dict[str, float], args: argparse.Namespace) -> None:
    """The paper's Table 1 layout, each (dataset, method) at the largest step that all of its seeds reached."""
    methods = [m for m in METHODS if any(c["method"] == m for c in cells)]
    lines = [
        "# D4MORL-style table (Hv), from the learning-curve cells",
        "",
        "Regenerated by `python benchmarks/learning_curves.py --report` from `learning_curves/cells/`. Each entry: "
        "our Hv at the largest gradient-step budget that all its seeds reached (in brackets), mean ± std over "
        "seeds (n), then the paper's value (1e6 steps, 50,000 trajectories). Our data: 1,000 regenerated "
        "trajectories. PRMORL with adapted w_bc, except where the column says fixed (cells evaluated at the "
        "fixed w_bc 0.5 only).",
        "",
        "| dataset | B ours / paper | " + " | ".join(column_label(m, cells) for m in methods) + " |",
        "| --- " * (len(methods) + 2) + "|",
    ]
    table = curves(cells)
    for name in sorted(behaviour):
        unit, paper = HV_UNITS[DATASETS[base_dataset(name)][0]], PAPER_HV[base_dataset(name)]
        row = [f"{behaviour[name] / unit:.3g} / {paper['B']}"]
        for method in methods:
            points = table.get((name, method), {})
            seeds = max((len(rows) for rows in points.values()), default=0)
            full = [step for step, rows in points.items() if len(rows) == seeds]
            if not full:
                row.append("-")
                continue
            step = max(full)
            row.append(f"{mean_std([r[0] for r in points[step]], unit)} [{step}] / {paper[BASE_METHOD[method]]}")
        lines.append(f"| {name} | " + " | ".join(row) + " |")
    write_text_atomic(args.table, "\n".join(lines) + "\n")


def plot(cells: list[dict[str, Any]], behaviour: dict[str, float], args: argparse.Namespace) -> None:
    """Hv against gradient steps and against training seconds, one figure per dataset."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("no plots: matplotlib is not installed (pip install 'sb3-prmorl[plot]')")
        return
    table = curves(cells)
    for name in behaviour:
        unit = HV_UNITS[DATASETS[base_dataset(name)][0]]
        figure, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
        for (dataset, method), points in sorted(table.items()):
            if dataset != name:
                continue
            steps = sorted(points)
            hv = [np.asarray([r[0] for r in points[s]]) / unit for s in steps]
            mean, std = np.array([h.mean() for h in hv]), np.array([h.std() for h in hv])
            seconds = [np.mean([r[3] for r in points[s]]) for s in steps]
            for axis, x in zip(axes, (steps, seconds), strict=True):
                seeds = f"n={len(hv[0])}" + ("" if len(hv[0]) == len(hv[-1]) else f", {len(hv[-1])} at {steps[-1]}")
                (line,) = axis.plot(x, mean, marker="o", label=f"{METHODS[method][0]} ({seeds})")
                axis.fill_between(x, mean - std, mean + std, color=line.get_color(), alpha=0.2)
        for axis, xlabel in zip(axes, ("gradient steps", "training wall-clock (s)"), strict=True):
            axis.axhline(behaviour[name] / unit, color="k", linestyle="--", label="B (ours)")
            axis.axhline(
                PAPER_HV[base_dataset(name)]["mse"], color="grey", linestyle=":", label="paper PRMORL MSE (1e6 steps)"
            )
            axis.set_xlabel(xlabel)
        axes[0].set_ylabel(f"Hv ({unit:.0e})")
        axes[0].legend(fontsize=7)
        figure.suptitle(f"{name}: Hv over training (mean ± std over seeds)")
        figure.tight_layout()
        (args.out / "plots").mkdir(parents=True, exist_ok=True)
        figure.savefig(args.out / "plots" / f"{name}.png", dpi=100)
        plt.close(figure)


# --- main -----------------------------------------------------------------------------------------------------


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--pgmorl", type=Path, help="PGMORL policies folder (to collect data not yet cached)")
    parser.add_argument(
        "--datasets", nargs="+", default=["halfcheetah-amateur", "swimmer-amateur"], choices=DATASET_NAMES
    )
    parser.add_argument("--methods", nargs="+", default=["mse", "bcp", "morvs"], choices=METHODS)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--checkpoints", nargs="+", type=int, default=list(DEFAULT_CHECKPOINTS))
    parser.add_argument("--n-trajectories", type=int, default=1000)
    parser.add_argument("--episodes", type=int, default=5, help="episodes per preference")
    parser.add_argument("--preferences", type=int, help="evenly spaced preferences of the grid (default: all 101)")
    parser.add_argument("--no-adapt", action="store_true", help="PRMORL: evaluate the fixed w_bc front only")
    parser.add_argument("--intermediate-adapt-preferences", type=int, default=21)
    parser.add_argument("--diffusion-candidates", type=int, default=5, help="at intermediate checkpoints")
    parser.add_argument("--diffusion-final-candidates", type=int, default=50, help="at the last checkpoint")
    parser.add_argument("--threads", type=int, default=1, help="torch threads per cell")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/learning_curves"))
    parser.add_argument("--table", type=Path, default=Path("benchmarks/results/d4morl_table.md"), help="the table")
    parser.add_argument("--cache", type=Path, default=Path("benchmarks/cache/learning_curves"), help="model files")
    parser.add_argument("--cache-data", type=Path, default=Path("benchmarks/cache"), help="dataset cache")
    parser.add_argument("--allow-dirty", action="store_true", help="run on a library tree with uncommitted changes")
    parser.add_argument("--report", action="store_true", help="only rebuild the summary, plots and table")
    args = parser.parse_args()
    args.checkpoints = sorted(set(args.checkpoints))
    if args.report:
        report(args)
        return
    if code_version()["library_changes"] and not args.allow_dirty:
        raise SystemExit("sb3_prmorl/ has uncommitted changes: commit them (or pass --allow-dirty)")
    args.cache.mkdir(parents=True, exist_ok=True)
    for dataset_name in args.datasets:
        dataset = load_named_dataset(dataset_name, args)
        for method in args.methods:
            for seed in args.seeds:
                name = f"{dataset_name}_{method}_s{seed}"
                print(f"{name} ...", flush=True)
                run_cell(name, dataset_name, method, seed, dataset, args)
    report(args)


if __name__ == "__main__":
    main()
