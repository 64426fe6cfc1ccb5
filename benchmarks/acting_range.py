"""
Acting within the data's preferences: each learning-curve model's front with ``act_within_data_preferences`` off
and on.

Trained with theta 0, a PRMORL model's actor and critic have seen only the data's behaviour preferences; the
evaluation grid runs beyond them. This reloads the models that ``benchmarks/learning_curves.py`` kept (its
``--cache`` folder; the model of a cell is the one of its last checkpoint, with its adapted ``w_bc`` where it was
adapted) and evaluates each twice on the same episodes: acting at the preference given, and at the nearest
preference inside the data's range. One cell per (dataset, method, seed) in ``<out>/cells``, with provenance;
``--report`` writes the table. The EU is split into the preferences inside the data's range and those beyond it.

With ``--bc-weights W ...`` each model is evaluated instead as trained (its own acting range, and its adapted
``w_bc`` where it was adapted) and at each fixed ``w_bc`` W, on the same episodes: the front along the
behaviour-cloning dimension of the preference (``w_bc = 1`` is the actor's pure imitation end), and how well
Algorithm 2's choice compares. With ``--adaptations NAME=JSON ...`` (alone or beside ``--bc-weights``) it is also
evaluated after adapting ``w_bc`` anew with those ``adapt_weight`` options, at the evaluation preferences with the
cells' seed: other settings of Algorithm 2, or the oracle grid. With ``--choose-acting-range`` each model is
evaluated once more after ``model.choose_acting_range`` (10 episodes per preference beyond the data's range in each
mode, seeded two above the episodes) has chosen between the two. With ``--flow-sampler`` beside ``--bc-weights``, a
Flow model is evaluated once more at each fixed ``w_bc`` acting with its behaviour flow (the Euler sampler, for the
same noise) rather than its one-step policy: how far the one-step policy's imitation end is from the behaviour model
it is distilled from.

Usage::

    python benchmarks/acting_range.py --datasets halfcheetah-amateur swimmer-amateur --methods diffusion mse \\
        --models benchmarks/cache/learning_curves --preferences 21 --episodes 2
    python benchmarks/acting_range.py --datasets halfcheetah-amateur swimmer-amateur --methods mse cvae \\
        --choose-acting-range --models CACHE --out benchmarks/results/acting_range_chosen
    python benchmarks/acting_range.py --report
    python benchmarks/acting_range.py --datasets mosb-walker2d-medium-replay --methods mse --bc-weights 0.2 0.5 0.9 1 \\
        --models CACHE --out benchmarks/results/bc_weight_sweep
    python benchmarks/acting_range.py --datasets mosb-hopper-medium --methods flow-defaults --bc-weights 0.5 1 \\
        --flow-sampler --models CACHE --out benchmarks/results/flow_imitation_end
    python benchmarks/acting_range.py --datasets mosb-walker2d-medium-replay --methods mse \\
        --adaptations 'clipped={"ratio_clip": 0.2}' 'iterations6={"n_iterations": 6}' --models CACHE \\
        --out benchmarks/results/adaptation_settings
"""

from __future__ import annotations

import argparse
import contextlib
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from core import (
    DATASETS,
    METHODS,
    RESULTS,
    CellStore,
    Timer,
    add_thread_option,
    format_value,
    grid_subset,
    made_on_other_data,
    provenance,
    require_clean_tree,
)
from curve_report import behaviour_range, in_behaviour_range

from sb3_prmorl import PRMORL, MODataset, evaluate_pareto_front
from sb3_prmorl._io import write_text_atomic


@dataclass(frozen=True)
class Variant:
    """
    One evaluation of a stored model.

    :param name: its key in the cell
    :param within_data: ``act_within_data_preferences``; ``None`` keeps the model's own (as it was saved: on for
        a Diffusion model trained at theta 0, off for MSE and CVAE)
    :param bc_weight: a fixed ``w_bc`` at every preference; ``None`` acts with the model's table
    :param adapt: options of ``model.adapt_weight`` to adapt ``w_bc`` anew before evaluating (``None``: keep the
        stored table)
    :param choose: let ``model.choose_acting_range`` set ``act_within_data_preferences`` from its own episodes
        (then ``within_data`` is ignored)
    :param flow_sampler: act with a Flow model's behaviour flow rather than its one-step policy
    """

    name: str
    within_data: bool | None = None
    bc_weight: float | None = None
    adapt: dict[str, Any] | None = None
    choose: bool = False
    flow_sampler: bool = False


def variants(args: argparse.Namespace) -> list[Variant]:
    """The evaluations of each model that the command line asks for: the two acting ranges, or "as trained" first."""
    if not args.bc_weights and not args.adaptations:
        chosen = [Variant("given_preference", within_data=False), Variant("within_data", within_data=True)]
    else:
        chosen = [Variant("as_trained")] + [Variant(f"w_bc_{w:g}", bc_weight=w) for w in args.bc_weights or []]
        if args.flow_sampler:
            chosen += [Variant(f"flow_w_bc_{w:g}", bc_weight=w, flow_sampler=True) for w in args.bc_weights or []]
        for spec in args.adaptations or []:
            label, _, options = spec.partition("=")
            chosen.append(Variant(f"adapt_{label}", adapt=json.loads(options or "{}")))
    if args.choose_acting_range:
        chosen.append(Variant("chosen", choose=True))
    return chosen


@contextlib.contextmanager
def acting_with_behaviour_flow(model: PRMORL) -> Iterator[None]:
    """Within the block, a Flow model acts with its behaviour flow's Euler sampler instead of its one-step policy,
    for the noise that ``FlowActor.sample`` draws (``z = 0`` when deterministic)."""
    actor = model.policy.actor
    if not hasattr(actor, "flow"):
        raise ValueError(f"--flow-sampler needs a Flow model, got a {model.policy_class.__name__}")

    def flow_actions(condition: th.Tensor, noise: th.Tensor, _: th.Tensor | None = None) -> th.Tensor:
        return actor.flow.sample(condition, noise)

    actor.one_step_actions = flow_actions
    try:
        yield
    finally:
        del actor.one_step_actions


def run_cell(
    dataset_name: str, dataset: MODataset, method: str, seed: int, args: argparse.Namespace, store: CellStore
) -> None:
    """Evaluate one model in each variant that :func:`variants` names, on the same episodes."""
    name = f"{dataset_name}_{method}_s{seed}"
    fingerprint = dataset.fingerprint()
    evaluations = variants(args)
    stored = store.load(name)
    if stored is not None:
        if made_on_other_data(stored, fingerprint):
            print(f"  {name}: kept, but made on other data than these (its data fingerprint differs)", flush=True)
        if stored_variants(stored) != [v.name for v in evaluations]:
            print(f"  {name}: kept, made with other variants {stored_variants(stored)}; use another --out", flush=True)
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
    inside = in_behaviour_range(behaviour_range(dataset))(preferences)
    cell: dict[str, Any] = {
        "cell": name, "dataset": dataset_name, "method": method, "seed": seed, "model": str(model_path),
        "model_steps": model.num_timesteps, "adapted": model.bc_weights is not None, "data_fingerprint": fingerprint,
        **provenance(),
        "protocol": {"n_preferences": len(preferences), "n_episodes": args.episodes, "seed": seed,
                     "n_action_candidates": getattr(model.policy, "n_action_candidates", None)},
        "data_preference_range": model.data_preference_range, "variants": [v.name for v in evaluations],
        "adaptations": {v.name: v.adapt for v in evaluations if v.adapt is not None},
    }  # fmt: skip
    stored_weights, own_range = model.bc_weights, model.act_within_data_preferences
    for variant in evaluations:
        model.act_within_data_preferences = own_range if variant.within_data is None else variant.within_data
        model.bc_weights = stored_weights  # an earlier variant's re-adaptation must not carry over
        adapt_seconds = None
        if variant.adapt is not None:
            # As the learning-curve cells adapt: at the evaluation preferences, seeded one above the episodes.
            with Timer() as adapting:
                model.adapt_weight(data.env_id, preferences, seed=seed + 1, replace=True, **variant.adapt)
            adapt_seconds = adapting.seconds
        choice = None
        if variant.choose:
            # Its own episodes (a stream apart from the evaluation's), at the cell's adapted weights.
            with Timer() as choosing:
                choice = model.choose_acting_range(data.env_id, preferences, seed=seed + 2).as_dict()
            choice["seconds"] = choosing.seconds
        acting = acting_with_behaviour_flow(model) if variant.flow_sampler else contextlib.nullcontext()
        with Timer() as timer, acting:
            result = evaluate_pareto_front(
                model, data.env_id, preferences, n_episodes=args.episodes, bc_weight=variant.bc_weight, seed=seed
            )
        utility = (preferences * result.mean_returns).sum(axis=1)
        cell[variant.name] = {
            "hypervolume": result.hypervolume, "expected_utility": result.expected_utility,
            "eu_inside_range": float(utility[inside].mean()),
            "eu_beyond_range": float(utility[~inside].mean()) if (~inside).any() else None,
            "mean_returns": np.asarray(result.mean_returns).round(3).tolist(),
            "bc_weights": np.asarray(result.bc_weights).round(4).tolist(), "seconds": timer.seconds,
            "adapt_seconds": adapt_seconds, "acting_range_choice": choice,
            "act_within_data_preferences": model.act_within_data_preferences,
        }  # fmt: skip
        print(f"  {name} {variant.name}: Hv {result.hypervolume:.4g}, EU {result.expected_utility:.5g}", flush=True)
    store.save(name, cell)


def stored_variants(cell: dict[str, Any]) -> list[str]:
    """The variants a cell holds (cells made before ``--bc-weights`` existed hold the two acting ranges)."""
    return cell.get("variants", ["as_trained", "within_data"])


def acted_at_given_preference(cell: dict[str, Any]) -> bool:
    """Whether the cell predates per-variant acting ranges: then every variant but ``within_data`` acted at the
    preference given, "as_trained" too, whatever the model's own setting."""
    return any("act_within_data_preferences" not in cell[name] for name in stored_variants(cell))


def report(args: argparse.Namespace) -> None:
    """The tables over the cells: mean ± std over seeds of each variant's Hv and EU (one table per variant set)."""
    cells = CellStore(args.out / "cells").cells()
    groups: dict[tuple[str, ...], dict[tuple[str, str], list[dict[str, Any]]]] = {}
    for cell in cells:
        by_method = groups.setdefault(tuple(stored_variants(cell)), {})
        by_method.setdefault((cell["dataset"], cell["method"]), []).append(cell)
    lines = [
        "# Learning-curve models evaluated again: acting within the data's preferences, and at fixed w_bc",
        "",
        f"Made by `benchmarks/acting_range.py` from `{args.out.name}/cells/` (each records its command, commit, model "
        "and protocol). Each learning-curve model (its last checkpoint) evaluated on the same episodes in each "
        "variant: as trained (with its adapted `w_bc` where it was adapted, and its own acting range); at the "
        "preference given or within the data's preferences (`act_within_data_preferences` off or on); or at a fixed "
        "`w_bc`. EU beyond: over the evaluation preferences outside the data's range of behaviour "
        "preferences. Mean ± std over seeds (n).",
    ]
    legacy = sorted({c["method"] for c in cells if acted_at_given_preference(c)})
    if any(METHODS[m].policy == "DiffusionPolicy" for m in legacy):
        lines += [
            "",
            "Cells that do not record each variant's `act_within_data_preferences` acted at the preference given in "
            "every variant but `within data`, as trained included, while a Diffusion model trained at theta 0 acts "
            "within the data's preferences: their Diffusion rows' \"as trained\" is acting at the preference given.",
        ]
    for names, by_method in sorted(groups.items()):
        keys = [("hypervolume", "Hv"), ("expected_utility", "EU")]
        if "within_data" in names:
            keys.append(("eu_beyond_range", "EU beyond"))
        header = ["dataset", "method", "protocol"]
        header += [f"{label}, {variant.replace('_', ' ')}" for _, label in keys for variant in names]
        lines += ["", "| " + " | ".join(header) + " |", "| --- " * len(header) + "|"]
        for (dataset, method), group in sorted(by_method.items()):
            unit = DATASETS[dataset].hv_unit
            protocol = group[0]["protocol"]
            row = [dataset, METHODS[method].label, f"{protocol['n_preferences']} x {protocol['n_episodes']}"]
            for key, _ in keys:
                scale = unit if key == "hypervolume" else 1.0
                for variant in names:
                    values = [c[variant][key] for c in group if c[variant][key] is not None]
                    row.append(f"{format_value(values, scale, 4)} (n={len(values)})")
            lines.append("| " + " | ".join(row) + " |")
    write_text_atomic(args.out / "report.md", "\n".join(lines) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--datasets", nargs="+", default=["halfcheetah-amateur", "swimmer-amateur"], choices=DATASETS)
    parser.add_argument("--methods", nargs="+", default=["diffusion", "mse"], choices=list(METHODS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--models", type=Path, default=Path("benchmarks/cache/learning_curves"))
    parser.add_argument("--preferences", type=int, help="evenly spaced preferences of the grid (default: all 101)")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--diffusion-candidates", type=int, default=50)
    parser.add_argument(
        "--bc-weights", nargs="+", type=float, help="evaluate as trained and at each of these fixed w_bc instead"
    )
    parser.add_argument(
        "--adaptations",
        nargs="+",
        metavar="NAME=JSON",
        help="evaluate as trained and after adapting w_bc anew with these adapt_weight options, e.g. "
        '\'unclipped={"ratio_clip": null}\' \'oracle={"method": "oracle"}\'',
    )
    parser.add_argument(
        "--choose-acting-range",
        action="store_true",
        help="also evaluate after model.choose_acting_range has set act_within_data_preferences from its own episodes",
    )
    parser.add_argument(
        "--flow-sampler",
        action="store_true",
        help="with --bc-weights: also evaluate a Flow model at each of them acting with its behaviour flow",
    )
    parser.add_argument("--cache-data", type=Path, default=Path("benchmarks/cache"))
    parser.add_argument("--out", type=Path, default=RESULTS / "acting_range")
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
