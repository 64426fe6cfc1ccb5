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
checkpoints and ``--diffusion-final-candidates`` at the last; ``--diffusion-adapt-candidates`` makes its adaptation
(six evaluations' worth of episodes) sample fewer. Each checkpoint records the protocol it used.

A cell evaluated with ``--no-adapt`` gains the adapted front of its last checkpoint when the same command runs
again without ``--no-adapt``: its stored model adapts and is evaluated there, and nothing is retrained.

Cells are JSON files, ``<out>/cells/<dataset>_<method>_s<seed>.json``, written atomically after every
checkpoint together with the model (``<cache>/<cell>.zip``), so an interrupted run resumes at its last
checkpoint (the sampling generator then restarts from the seed, which the cell records as ``resumed_at``).
A cell records the commit it was created on, and each checkpoint the commit that computed it (of the library
imported, wherever the command runs); a run refuses to run on a library tree with uncommitted changes unless
``--allow-dirty`` is given (then the cell says so). ``--report`` rebuilds the markdown summary, the plots (Hv
against gradient steps and against training wall-clock, mean and std over seeds, with B and the paper's value)
and ``d4morl_table.md`` (each cell at the largest budget all its seeds reached) from the cells alone.

Datasets and methods come from the benchmark core's registries (``benchmarks/core.py``): the D4MORL-style sets,
their gap variants, and the MOSB-style single-preference sets (``mosb-halfcheetah-medium``, ...; made by
``benchmarks/make_mosb_datasets.py``, on which PRMORL trains at every preference, theta 1, with the paper's eta).

A dataset name may carry a preference-gap variant (``halfcheetah-amateur-gapped``, ``...-narrow``;
:func:`sb3_prmorl.data.preference_gap_variant`): its report adds the EU over the evaluation preferences inside the
gaps and outside them. ``--preferences N`` and ``--no-adapt`` make a cheaper screening protocol (N evenly spaced
preferences of the grid; the fixed-w_bc front only); give such cells their own ``--out`` (their table then goes
to ``<out>/table.md``).

Usage::

    nohup python benchmarks/learning_curves.py --pgmorl /work/shared/pgmorl --datasets halfcheetah-amateur \\
        --methods mse bcp --seeds 0 1 2 &                          # fills cells; rerun to resume
    python benchmarks/learning_curves.py --report                  # summary, plots and table from the cells
    python benchmarks/learning_curves.py --datasets mosb-halfcheetah-medium --methods mse bcp \\
        --checkpoints 10000 20000 --out benchmarks/results/mosb_curves --table benchmarks/results/mosb_curves/table.md
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from core import (
    DATASETS,
    METHODS,
    CellStore,
    Method,
    Timer,
    add_thread_option,
    code_version,
    format_value,
    front_metrics,
    made_on_other_data,
    model_kwargs,
    provenance,
    require_clean_tree,
    run_cells,
    utc_now,
)

from sb3_prmorl import PRMORL
from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.acting_range import beyond_data_range
from sb3_prmorl.cli import behaviour_row
from sb3_prmorl.data import MODataset, in_preference_gaps
from sb3_prmorl.evaluation import evaluate_pareto_front
from sb3_prmorl.intervals import aggregate_interval, probability_of_improvement
from sb3_prmorl.metrics import expected_utility_max, hypervolume
from sb3_prmorl.preferences import evaluation_preferences

DEFAULT_CHECKPOINTS = (2_500, 5_000, 10_000, 20_000)
DEFAULT_OUT = Path("benchmarks/results/learning_curves")
DEFAULT_TABLE = Path("benchmarks/results/d4morl_table.md")


def load_named_dataset(name: str, args: argparse.Namespace) -> MODataset:
    """A registry dataset, read from the ``--cache-data`` folder."""
    return DATASETS[name].load(args.cache_data, args.pgmorl, args.n_trajectories)


def grid_subset(n_objectives: int, n_preferences: int | None, divisions: int | None = None) -> np.ndarray:
    """
    The evaluation grid, or ``n_preferences`` evenly spaced points of it (a cheaper screening protocol).

    :param divisions: the grid's lattice divisions (``None``: the default grid, 101 points for 2 objectives)
    """
    return evenly_spaced(evaluation_preferences(n_objectives, divisions), n_preferences)


def evenly_spaced(points: np.ndarray, n: int | None) -> np.ndarray:
    """``n`` evenly spaced rows of ``points``, first and last included (all of them for ``None`` or ``n >= len``)."""
    if n is None or n >= len(points):
        return points
    return points[np.linspace(0, len(points) - 1, n).round().astype(int)]


def checkpoint_preferences(point: dict[str, Any], n_objectives: int) -> np.ndarray:
    """The evaluation preferences of a stored checkpoint, rebuilt from its protocol record."""
    protocol = point["protocol"]
    return grid_subset(n_objectives, protocol["n_preferences"], protocol.get("divisions"))


@dataclass(frozen=True)
class Protocol:
    """
    How a cell trains and evaluates, besides its method and data (picklable: it travels to Ray workers).

    :param checkpoints: gradient steps at which to evaluate, ascending
    :param episodes: episodes per preference
    :param preferences: evenly spaced preferences of the grid (``None``: all of it)
    :param divisions: lattice divisions of the grid (``None``: the default, 100 for 2 objectives, 13 for 3)
    :param adapt: PRMORL: evaluate again after weight adaptation
    :param intermediate_adapt_preferences: preferences adapted at intermediate checkpoints
    :param diffusion_candidates: actions the Diffusion policy samples per state at intermediate checkpoints
    :param diffusion_final_candidates: the same at the last checkpoint
    :param diffusion_adapt_candidates: the same while adapting (``None``: as the evaluation of that checkpoint)
    :param threads: torch threads (and the CPUs a Ray task reserves)
    :param max_steps: cut episodes after this many steps (smoke runs only; ``None``: the env's limit)
    """

    checkpoints: tuple[int, ...] = DEFAULT_CHECKPOINTS
    episodes: int = 5
    preferences: int | None = None
    divisions: int | None = None
    adapt: bool = True
    intermediate_adapt_preferences: int = 21
    diffusion_candidates: int = 5
    diffusion_final_candidates: int = 50
    diffusion_adapt_candidates: int | None = None
    threads: int = 1
    max_steps: int | None = None


@dataclass(frozen=True)
class CellTask:
    """
    One cell: a (dataset, method, seed) trained through the protocol's checkpoints.

    :param name: the cell's file stem
    :param dataset: the dataset's name
    :param method: a key of the method registry
    :param seed: seed of training, evaluation and adaptation
    :param env_id: the env evaluated in
    :param model_kwargs: constructor arguments (:func:`core.model_kwargs`)
    :param protocol: checkpoints and evaluation
    :param ref_point: the data's hypervolume reference point (``None``: the origin)
    :param data_fingerprint: :meth:`~sb3_prmorl.data.MODataset.fingerprint` of the training data, recorded in
        the cell; a stored cell made on other data is not extended
    """

    name: str
    dataset: str
    method: str
    seed: int
    env_id: str
    model_kwargs: dict[str, Any]
    protocol: Protocol
    ref_point: tuple[float, ...] | None = None
    data_fingerprint: str | None = None

    @property
    def threads(self) -> int:
        """The CPUs its Ray task reserves."""
        return self.protocol.threads

    def is_complete(self, cell: dict[str, Any] | None) -> bool:
        """Whether a stored cell has every checkpoint of the protocol, and the last one's adapted front if asked."""
        points = (cell or {}).get("checkpoints", [])
        if not {point["step"] for point in points} >= set(self.protocol.checkpoints):
            return False
        return not self.lacks_final_adaptation(points)

    def lacks_final_adaptation(self, points: list[dict[str, Any]]) -> bool:
        """Whether the protocol adapts PRMORL's ``w_bc`` but the cell's last checkpoint has no adapted front."""
        return bool(points) and self.protocol.adapt and METHODS[self.method].is_prmorl and "adapted" not in points[-1]


def checkpoint_protocol(model: Any, task: CellTask, final: bool) -> tuple[np.ndarray, dict[str, Any]]:
    """
    The evaluation preferences of a checkpoint and the record of its protocol; sets the number of actions a
    Diffusion policy samples for it.
    """
    protocol = task.protocol
    preferences = grid_subset(model.n_objectives, protocol.preferences, protocol.divisions)
    record: dict[str, Any] = {"n_preferences": len(preferences), "n_episodes": protocol.episodes, "seed": task.seed}
    if protocol.divisions is not None:
        record["divisions"] = protocol.divisions
    if protocol.max_steps is not None:
        record["max_steps"] = protocol.max_steps
    if task.ref_point is not None:
        record["ref_point"] = list(task.ref_point)
    if isinstance(model, PRMORL):
        record["act_within_data_preferences"] = model.act_within_data_preferences  # its default changed once
        if model.policy_class.__name__ == "DiffusionPolicy":
            model.n_action_candidates = protocol.diffusion_final_candidates if final else protocol.diffusion_candidates
            record["n_action_candidates"] = model.n_action_candidates
    return preferences, record


def front_evaluator(model: Any, task: CellTask, preferences: np.ndarray) -> Callable[..., dict[str, Any]]:
    """``front(**kwargs)``: the metrics of the model's front on the checkpoint's preferences, with its seconds."""
    protocol = task.protocol
    evaluation = {"n_episodes": protocol.episodes, "seed": task.seed, "ref_point": task.ref_point,
                  "max_steps": protocol.max_steps}  # fmt: skip

    def front(**kwargs: Any) -> dict[str, Any]:
        with Timer() as timer:
            result = evaluate_pareto_front(model, task.env_id, preferences, **evaluation, **kwargs)
        return {**front_metrics(result), "seconds": timer.seconds}

    return front


def evaluate_checkpoint(model: Any, task: CellTask, final: bool) -> tuple[dict[str, Any], dict[str, Any]]:
    """The fronts of one checkpoint (``fixed`` and ``adapted`` for PRMORL, ``front`` otherwise) and the protocol."""
    preferences, record = checkpoint_protocol(model, task, final)
    front = front_evaluator(model, task, preferences)
    if not isinstance(model, PRMORL):
        return {"front": front()}, record
    fronts = {"fixed": front(bc_weight=model.default_bc_weight)}
    if task.protocol.adapt:
        fronts["adapted"] = adapted_front(model, task, preferences, final, record, front)
    return fronts, record


def complete_final_adaptation(model: PRMORL, task: CellTask, cell: dict[str, Any]) -> None:
    """
    Add the adapted front to the last checkpoint of a cell evaluated without adaptation, from its stored model,
    with the protocol that evaluated its fixed front.
    """
    point = cell["checkpoints"][-1]
    if model.num_timesteps != point["step"]:
        raise SystemExit(
            f"{task.name}: its model is at step {model.num_timesteps}, its last checkpoint at {point['step']}"
        )
    preferences, record = checkpoint_protocol(model, task, point["final_protocol"])
    differs = {key: (point["protocol"].get(key), value) for key, value in record.items()
               if point["protocol"].get(key) != value}  # fmt: skip
    if differs:
        raise SystemExit(
            f"{task.name}: its step-{point['step']} front was evaluated with another protocol (stored, asked): "
            f"{differs}; run with that protocol to add its adapted front"
        )
    adaptation: dict[str, Any] = {}
    point["adapted"] = adapted_front(model, task, preferences, point["final_protocol"], adaptation,
                                     front_evaluator(model, task, preferences))  # fmt: skip
    point["protocol"].update(adaptation)
    point["adapted_code"], point["adapted_utc"] = code_version(), utc_now()
    print(f"  {task.name} @ {point['step']}: adapted Hv {point['adapted']['hypervolume']:.4g}", flush=True)


def adapted_front(
    model: PRMORL,
    task: CellTask,
    preferences: np.ndarray,
    final: bool,
    record: dict[str, Any],
    front: Callable[..., dict[str, Any]],
) -> dict[str, Any]:
    """Adapt ``w_bc`` (Algorithm 2) for one checkpoint, noting how in ``record``, and evaluate the adapted front."""
    protocol = task.protocol
    adapt_at = preferences if final else evenly_spaced(preferences, protocol.intermediate_adapt_preferences)
    fewer = model.policy_class.__name__ == "DiffusionPolicy" and protocol.diffusion_adapt_candidates is not None
    if fewer:
        evaluating_candidates = model.n_action_candidates
        model.n_action_candidates = protocol.diffusion_adapt_candidates
        record["adapt_action_candidates"] = protocol.diffusion_adapt_candidates
    with Timer() as timer:
        model.adapt_weight(task.env_id, adapt_at, seed=task.seed + 1, replace=True, max_steps=protocol.max_steps)
    if fewer:
        model.n_action_candidates = evaluating_candidates
    record.update(adapt_preferences=len(adapt_at), adapt_seconds=timer.seconds)
    result = front()
    result["bc_weights"] = model.bc_weights_for(preferences).round(4).tolist()
    return result


def train_cell(
    task: CellTask,
    dataset: MODataset,
    resume: tuple[dict[str, Any], Any] | None = None,
    on_checkpoint: Callable[[dict[str, Any], Any], None] | None = None,
) -> dict[str, Any]:
    """
    Train one cell through its checkpoints, evaluating at each; returns the cell (what its JSON holds).

    :param task: the cell
    :param dataset: its training data
    :param resume: a stored cell and its model, to go on from their last checkpoint
    :param on_checkpoint: ``(cell, model)`` after each checkpoint (to store both)
    """
    spec, protocol = METHODS[task.method], task.protocol
    th.set_num_threads(protocol.threads)
    if resume is not None:
        cell, model = resume
        cell.setdefault("resumed_at", []).append(model.num_timesteps)
    else:
        model = spec.model_class(spec.policy, dataset=dataset, seed=task.seed, device="cpu", **task.model_kwargs)
        cell = {
            "cell": task.name, "dataset": task.dataset, "method": task.method, "label": spec.label, "seed": task.seed,
            "policy": spec.policy, "model_kwargs": task.model_kwargs, "n_trajectories": dataset.n_trajectories,
            "data_fingerprint": task.data_fingerprint, "env_id": task.env_id, **provenance(), "checkpoints": [],
            "train_seconds": 0.0,
        }  # fmt: skip
        if cell["code"]["library_changes"]:
            cell["code"]["allowed_dirty"] = True
    if resume is not None and task.lacks_final_adaptation(cell["checkpoints"]):
        complete_final_adaptation(model, task, cell)
        if on_checkpoint is not None:
            on_checkpoint(cell, model)
    code = code_version()  # a resumed cell's later checkpoints may come from newer code than its first
    done = [point["step"] for point in cell["checkpoints"]]
    for step in (step for step in protocol.checkpoints if step > max(done, default=0)):
        load, timer = os.getloadavg()[0], Timer()
        with timer:
            model.learn(step - model.num_timesteps, reset_num_timesteps=False)
        cell["train_seconds"] += timer.seconds
        final = step == max(protocol.checkpoints)
        fronts, record = evaluate_checkpoint(model, task, final)
        cell["checkpoints"].append(
            {"step": step, "train_seconds": cell["train_seconds"], "load_average": load, "final_protocol": final,
             "protocol": record, **fronts, "code": code, "finished_utc": utc_now()}
        )  # fmt: skip
        if on_checkpoint is not None:
            on_checkpoint(cell, model)
        summary = ", ".join(f"{variant} Hv {front['hypervolume']:.4g}" for variant, front in fronts.items())
        print(f"  {task.name} @ {step}: {summary} (train {cell['train_seconds']:.0f} s)", flush=True)
    return cell


def run_resumable(task: CellTask, dataset: MODataset, store: CellStore, cache: Path) -> dict[str, Any]:
    """
    :func:`train_cell` in this process, storing the cell and its model (``<cache>/<cell>.zip``) after every
    checkpoint, and going on from the last stored one.
    """
    model_path = cache / f"{task.name}.zip"
    cell = store.load(task.name)
    resume = None
    if cell and cell.get("checkpoints"):
        if not model_path.exists():
            raise SystemExit(
                f"{store.path(task.name)} has checkpoints but its model {model_path} is gone: delete the cell to "
                "rerun it"
            )
        resume = (cell, METHODS[task.method].model_class.load(model_path, dataset=dataset, device="cpu"))

    def save(cell: dict[str, Any], model: Any) -> None:
        model.save(model_path)
        store.save(task.name, cell)

    return train_cell(task, dataset, resume, save)


def cells_on_other_data(tasks: Sequence[CellTask], stored: dict[str, Any], store: CellStore) -> list[str]:
    """
    The complete cells whose recorded data fingerprint differs from their task's (kept, and named in the run's
    output); an incomplete one would go on training on other data than it began with, so it is refused.

    :param stored: each task's stored cell (``None`` where it has none), by task name
    :raises SystemExit: naming the incomplete cells made on other data
    """
    elsewhere = [task for task in tasks if made_on_other_data(stored[task.name], task.data_fingerprint)]
    unfinished = [str(store.path(task.name)) for task in elsewhere if not task.is_complete(stored[task.name])]
    if unfinished:
        raise SystemExit(
            f"made on other data than the data here (their data fingerprints differ): {', '.join(unfinished)}; "
            "move them away to rerun them on these data"
        )
    return [task.name for task in elsewhere]


def run_on_cluster(tasks: Sequence[CellTask], datasets: dict[str, MODataset], store: CellStore, address: str) -> None:
    """
    Each incomplete cell as one Ray task, run whole (a cell cut off here or on a dead worker starts afresh; no
    model is cached), and stored here when it returns: a complete cell already stored (by another sweep, or by a
    retry's twin) is kept as it is.
    """

    def store_whole(task: CellTask, cell: dict[str, Any]) -> None:
        stored = store.load(task.name)
        if task.is_complete(stored):
            print(f"  {task.name}: stored by another writer meanwhile; kept its file", flush=True)
        elif stored is None:
            store.create(task.name, cell)
        else:
            store.save(task.name, cell)  # replaces the incomplete cell this sweep ran again whole

    run_cells(tasks, datasets, train_cell, store_whole, address, modules=(__name__,))


# --- report ---------------------------------------------------------------------------------------------------


def main_variant(cell: dict[str, Any]) -> str:
    """
    The front a method is ranked by: PRMORL's adapted one (else its fixed one), a baseline's only one; a cell whose
    last checkpoint alone was adapted later is ranked by that one there.
    """
    last = cell["checkpoints"][-1]
    return next(variant for variant in ("adapted", "front", "fixed") if variant in last)


def report_methods(cells: list[dict[str, Any]]) -> dict[str, Method]:
    """
    Each cell's method: the registry's entry, or for a method this registry lacks (a variant that a newer checkout
    added, or one since removed) its base method relabelled with the cell's own label and arguments, so that a
    report never depends on which checkout's registry reads the cells.
    """
    methods: dict[str, Method] = {}
    for cell in cells:
        name = cell["method"]
        if name in METHODS:
            methods[name] = METHODS[name]
        elif name not in methods:
            base = METHODS[name.split("-")[0]]
            methods[name] = replace(base, label=cell["label"], kwargs=cell.get("model_kwargs", {}))
    return methods


def front_eum(front: dict[str, Any], point: dict[str, Any]) -> float:
    """A front of checkpoint ``point``: its EUM as recorded, or for cells older than that record, from its returns."""
    if "expected_utility_max" in front:
        return front["expected_utility_max"]
    returns = np.asarray(front["mean_returns"])
    return expected_utility_max(checkpoint_preferences(point, returns.shape[1]), returns)


def curves(cells: list[dict[str, Any]], variant: str | None = None) -> dict[tuple[str, str], dict[int, list]]:
    """(dataset, method) -> step -> [(hv, sp, eu, train_seconds, eum) per seed]."""
    table: dict[tuple[str, str], dict[int, list]] = {}
    for cell in cells:
        key = variant or main_variant(cell)
        for point in cell["checkpoints"]:
            if key in point:
                front = point[key]
                row = (front["hypervolume"], front["sparsity"], front["expected_utility"], point["train_seconds"],
                       front_eum(front, point))  # fmt: skip
                table.setdefault((cell["dataset"], cell["method"]), {}).setdefault(point["step"], []).append(row)
    return table


def final_rows(points: dict[int, list]) -> tuple[int, list] | None:
    """Of one (dataset, method)'s :func:`curves` entry, the largest step that all its seeds reached, and its rows."""
    seeds = max((len(rows) for rows in points.values()), default=0)
    full = [step for step, rows in points.items() if len(rows) == seeds]
    return (max(full), points[max(full)]) if full else None


def mean_std(values: Sequence[float], unit: float = 1.0, digits: int = 3) -> str:
    """:func:`format_value` with the number of seeds."""
    return f"{format_value(values, unit, digits)} (n={len(values)})"


def report(args: argparse.Namespace) -> None:
    """Write the summary markdown, the plots and ``d4morl_table.md`` from the cells."""
    cells = CellStore(args.out / "cells").cells()
    datasets = sorted({cell["dataset"] for cell in cells})
    methods = report_methods(cells)
    loaded = {name: load_named_dataset(name, args) for name in datasets}
    behaviour = {
        name: behaviour_row(data, DATASETS[name].reference(data.n_objectives))[1] for name, data in loaded.items()
    }
    lines = [
        "# Learning curves",
        "",
        f"Made by `benchmarks/learning_curves.py` from the cells in `{args.out.name}/cells/` (each records its "
        "command, commit, machine and per-checkpoint protocol). Hv in the paper's units (D4MORL HalfCheetah 1e6, "
        "Swimmer 1e4, MOSB 1e7; three-objective Hopper 1e9 against morl-baselines' reference point, -100 per "
        "objective; B is the data's own front, D in the paper's MOSB table), mean ± std over seeds "
        "(n = seeds). PRMORL: adapted w_bc (Algorithm 2) unless the column says fixed; intermediate checkpoints "
        "adapt at fewer preferences (see the module docstring); the last checkpoint uses the full protocol. "
        "Train s: training wall-clock to that checkpoint (evaluation excluded), mean over seeds.",
        "",
        "Commits (of the cells and of each checkpoint, where recorded): "
        + ", ".join(
            sorted(
                {
                    code["commit"][:8] + (" (dirty)" if code["library_changes"] else "")
                    for c in cells
                    for code in (c["code"], *(p["code"] for p in c["checkpoints"] if "code" in p))
                }
            )
        )
        + ".",  # fmt: skip
        "",
        precision_line(cells),
        "",
    ]
    for name in datasets:
        data = DATASETS[name]
        paper_b = data.paper_hv.get("B", "-")
        lines += [f"## {name}", "", f"B = {behaviour[name] / data.hv_unit:.3g}, paper's B (full data) = {paper_b}.", ""]
        # EU differences between methods are a fraction of a percent: give it more digits.
        # EUM (the online-MORL literature's and morl-baselines' expected utility: any point of the front may serve
        # any preference) beside the paper's EU (the return reached at each preference).
        for metric, index, digits in (("Hv", 0, 3), ("EU", 2, 5), ("EUM", 4, 5), ("Sp", 1, 3)):
            # Only the paper's hypervolumes are known: the other metrics' tables have no paper column.
            paper_column = index == 0
            lines += [
                f"### {metric}",
                "",
                "| method | step | value | train s |" + (" paper Hv |" if paper_column else ""),
                "| --- | --- | --- | --- |" + (" --- |" if paper_column else ""),
            ]
            for variant in (None, "fixed"):
                for (dataset, method), points in sorted(curves(cells, variant).items()):
                    if dataset != name or (variant == "fixed" and not methods[method].is_prmorl):
                        continue
                    label = methods[method].label + (" (w_bc fixed 0.5)" if variant else "")
                    for step, rows in sorted(points.items()):
                        values = [row[index] for row in rows]
                        seconds = np.mean([row[3] for row in rows])
                        value = mean_std(values, data.hv_unit if index == 0 else 1.0, digits)
                        paper = f" {data.paper_hv.get(methods[method].base, '-')} |" if paper_column else ""
                        lines.append(f"| {label} | {step} | {value} | {seconds:.0f} |{paper}")
            lines.append("")
        if data.gap_variant:
            lines += utility_split_lines(
                name,
                cells,
                lambda preferences, metadata=loaded[name].metadata: in_preference_gaps(preferences, metadata),
                "inside and outside the preference gaps",
            )
        # Preferences beyond the data's own range of behaviour preferences are extrapolation for every method.
        data_range = behaviour_range(loaded[name])
        lines += utility_split_lines(
            name,
            cells,
            in_behaviour_range(data_range),
            "inside and outside the data's range of behaviour preferences "
            f"(w_1 in [{data_range[0][0]:.2f}, {data_range[1][0]:.2f}])",
        )
        reference = data.reference(loaded[name].n_objectives)
        lines += coverage_lines(name, cells, loaded[name].behaviour_front(), behaviour[name], reference)
    lines += interval_lines(cells, behaviour)
    write_text_atomic(args.out / "learning_curves.md", "\n".join(lines) + "\n")
    write_d4morl_table(cells, behaviour, args)
    plot(cells, behaviour, args)
    plot_fronts(cells, loaded, args)


def interval_lines(cells: list[dict[str, Any]], behaviour: dict[str, float], reference: str = "bcp") -> list[str]:
    """
    Each method across datasets, with 95% stratified bootstrap intervals (:mod:`sb3_prmorl.intervals`): the IQM and
    the mean of Hv / B over all its runs, and the probability that one of its runs beats one of ``reference``'s on
    Hv and on EU. The whole datasets and their preference-gap variants are two groups; a group's datasets are those
    that ``reference`` ran on (2 seeds or more), and a method enters it only with 2 seeds or more on every one. Each
    (dataset, method) counts at the largest step that all its seeds reached, as the D4MORL table does.
    """
    methods, table = report_methods(cells), curves(cells)
    finals = {key: final for key, points in table.items() if (final := final_rows(points)) and len(final[1]) >= 2}
    lines = [
        "## Across datasets, with 95% stratified bootstrap intervals",
        "",
        f"Hv / B (B: each dataset's own front) and the probability of improvement over {METHODS[reference].label} "
        "(P(X > Y): the chance that a run of the method beats one of the reference on the same dataset, averaged "
        "over datasets; 0.5 is a tie). Each dataset's seeds are resampled apart from the others' (2,000 "
        "resamples, percentile intervals; with 3 seeds a dataset, an interval says more across datasets than "
        "within one). Step: the budget of each (dataset, method), as in the tables above.",
        "",
    ]
    groups = {"whole data": [], "preference-gap variants": []}
    for name in sorted(behaviour):
        if (name, reference) in finals:
            groups["preference-gap variants" if DATASETS[name].gap_variant else "whole data"].append(name)
    for group, names in groups.items():
        if not names:
            continue
        lines += [
            f"### {group}: {', '.join(names)}",
            "",
            "| method | steps | Hv / B IQM | Hv / B mean | P(Hv > ref) | P(EU > ref) |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for method in sorted({m for (_, m) in finals}, key=lambda m: methods[m].label):
            if not all((name, method) in finals for name in names):
                continue
            runs = [finals[name, method][1] for name in names]
            hv = [[row[0] / behaviour[name] for row in rows] for name, rows in zip(names, runs, strict=True)]
            steps = sorted({finals[name, method][0] for name in names})
            cells_row = [methods[method].label, ", ".join(str(step) for step in steps),
                         aggregate_interval(hv).format(), aggregate_interval(hv, np.mean).format()]  # fmt: skip
            if method == reference:
                cells_row += ["-", "-"]
            else:
                ref_runs = [finals[name, reference][1] for name in names]
                for index in (0, 2):
                    ours = [[row[index] for row in rows] for rows in runs]
                    theirs = [[row[index] for row in rows] for rows in ref_runs]
                    cells_row.append(probability_of_improvement(ours, theirs).format(2))
            lines.append("| " + " | ".join(cells_row) + " |")
        lines.append("")
    return lines


def utility_split_lines(
    name: str, cells: list[dict[str, Any]], inside: Callable[[np.ndarray], np.ndarray], title: str
) -> list[str]:
    """
    EU (mean of ``w . R(w)``) over the evaluation preferences that ``inside`` marks and over the others, per method
    at its last checkpoint, mean ± std over seeds.
    """
    methods = report_methods(cells)
    rows: dict[str, dict[str, list[float]]] = {}
    for cell in cells:
        if cell["dataset"] != name:
            continue
        point, variant = cell["checkpoints"][-1], main_variant(cell)
        returns = np.asarray(point[variant]["mean_returns"])
        preferences = checkpoint_preferences(point, returns.shape[1])
        utility, mask = (preferences * returns).sum(axis=1), inside(preferences)
        label = f"{methods[cell['method']].label} ({variant}, step {point['step']})"
        for where, part in (("inside", mask), ("outside", ~mask)):
            seeds = rows.setdefault(label, {}).setdefault(where, [])
            if part.any():  # a screening grid may have no preference on one side
                seeds.append(float(utility[part].mean()))
    lines = [f"### EU {title}", "", "| method | inside | outside |", "| --- | --- | --- |"]
    lines += [f"| {label} | {format_value(v['inside'], 1, 5)} | {format_value(v['outside'], 1, 5)} |"
              for label, v in sorted(rows.items())]  # fmt: skip
    return [*lines, ""]


def precision_line(cells: list[dict[str, Any]]) -> str:
    """How many cells ran where the default precision is bfloat16, float32, or (older cells) was not recorded."""
    recorded = [cell["machine"].get("bf16") for cell in cells]
    bf16, float32, unknown = (sum(value is flag for value in recorded) for flag in (True, False, None))
    return (
        "Default precision (`use_bf16=None`: bfloat16 where the CPU has AMX or AVX512-BF16) on the machine of each "
        f"cell: bfloat16 {bf16}, float32 {float32}, not recorded {unknown} (cells "
        "made before the machine's record held it); one seed's result differs between the two."
    )


def coverage_lines(
    name: str, cells: list[dict[str, Any]], data_front: np.ndarray, behaviour_hv: float, reference: np.ndarray
) -> list[str]:
    """
    How each method's front (last checkpoint) and the data's front B cover each other, mean ± std over seeds: the
    hypervolume the front adds to B's, and the hypervolume of B's that the front leaves uncovered. A front can be
    at or beyond B at every preference and still have less Hv than B, where it has gaps that B's points fill.

    :param data_front: B's points
    :param behaviour_hv: B's Hv against ``reference``, as the report's B row gives it
    """
    methods = report_methods(cells)
    unit = DATASETS[name].hv_unit
    rows: dict[str, tuple[list[float], list[float]]] = {}
    for cell in cells:
        if cell["dataset"] != name:
            continue
        point, variant = cell["checkpoints"][-1], main_variant(cell)
        front = np.asarray(point[variant]["mean_returns"])
        union = hypervolume(np.vstack((front, data_front)), reference)
        beyond, uncovered = rows.setdefault(
            f"{methods[cell['method']].label} ({variant}, step {point['step']})", ([], [])
        )
        beyond.append(union - behaviour_hv)
        uncovered.append(union - hypervolume(front, reference))
    lines = [
        f"### Front against B (Hv in 1e{round(np.log10(unit))})",
        "",
        "| method | Hv beyond B | Hv of B left uncovered |",
        "| --- | --- | --- |",
    ]
    lines += [
        f"| {label} | {format_value(b, unit)} | {format_value(u, unit)} |" for label, (b, u) in sorted(rows.items())
    ]
    return [*lines, ""]


def table_path(out: Path, table: Path | None) -> Path:
    """Where the table goes: the one given, the D4MORL table for the default cells, else beside the cells (so a
    report of other cells never overwrites the D4MORL table)."""
    if table is not None:
        return table
    # Resolved, so that an absolute or otherwise spelt path to the default cells still names the D4MORL table.
    return DEFAULT_TABLE if out.resolve() == DEFAULT_OUT.resolve() else out / "table.md"


def behaviour_range(dataset: MODataset) -> list[list[float]]:
    """
    The per-objective ``[low, high]`` of the data's behaviour preferences: the range of the whole dataset (the same
    for every method), where a model's own range is that of its filtered data.
    """
    behaviour = dataset.estimated_preferences()
    return [behaviour.min(axis=0).tolist(), behaviour.max(axis=0).tolist()]


def in_behaviour_range(data_range: list[list[float]]) -> Callable[[np.ndarray], np.ndarray]:
    """Whether each preference lies within ``data_range`` (see :func:`behaviour_range`)."""
    return lambda preferences: ~beyond_data_range(preferences, data_range)


def column_label(method: str, cells: list[dict[str, Any]], methods: dict[str, Method]) -> str:
    """A method's label (``methods``: :func:`report_methods` of ``cells``), marked where its cells have only the
    fixed-w_bc front."""
    fixed_only = all(main_variant(c) == "fixed" for c in cells if c["method"] == method)
    return methods[method].label + (" (fixed w_bc 0.5)" if fixed_only else "")


def write_d4morl_table(cells: list[dict[str, Any]], behaviour: dict[str, float], args: argparse.Namespace) -> None:
    """The paper's Table 1 (or 2) layout, each (dataset, method) at the largest step that all its seeds reached."""
    methods = report_methods(cells)
    # Registry order first, then methods that only the cells know.
    columns = [m for m in METHODS if m in methods] + sorted(m for m in methods if m not in METHODS)
    mosb = all(DATASETS[name].is_mosb for name in behaviour)
    data = (
        "single-preference SAC data (`benchmarks/make_mosb_datasets.py`); the paper's values are its Table 2 (1e6 "
        "steps, D4RL's files)"
        if mosb
        else "1,000 regenerated trajectories; the paper's values are its Table 1 (1e6 steps, 50,000 trajectories)"
    )
    lines = [
        f"# {'MOSB' if mosb else 'D4MORL'}-style table (Hv), from the learning-curve cells",
        "",
        f"Regenerated by `python benchmarks/learning_curves.py --report` from `{args.out.name}/cells/`. Each entry: "
        "our Hv at the largest gradient-step budget that all its seeds reached (in brackets), mean ± std over "
        f"seeds (n), then the paper's value. Our data: {data}. PRMORL with adapted w_bc, except where the column "
        "says fixed (cells evaluated at the fixed w_bc 0.5 only).",
        "",
        "| dataset | B ours / paper | " + " | ".join(column_label(m, cells, methods) for m in columns) + " |",
        "| --- " * (len(columns) + 2) + "|",
    ]
    table = curves(cells)
    for name in sorted(behaviour):
        unit, paper = DATASETS[name].hv_unit, DATASETS[name].paper_hv
        row = [f"{behaviour[name] / unit:.3g} / {paper.get('B', '-')}"]
        for method in columns:
            final = final_rows(table.get((name, method), {}))
            if final is None:
                row.append("-")
                continue
            step, rows = final
            row.append(f"{mean_std([r[0] for r in rows], unit)} [{step}] / {paper.get(methods[method].base, '-')}")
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
    methods = report_methods(cells)
    table = curves(cells)
    for name in behaviour:
        unit = DATASETS[name].hv_unit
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
                (line,) = axis.plot(x, mean, marker="o", label=f"{methods[method].label} ({seeds})")
                axis.fill_between(x, mean - std, mean + std, color=line.get_color(), alpha=0.2)
        for axis, xlabel in zip(axes, ("gradient steps", "training wall-clock (s)"), strict=True):
            axis.axhline(behaviour[name] / unit, color="k", linestyle="--", label="B (ours)")
            if "mse" in DATASETS[name].paper_hv:
                axis.axhline(
                    DATASETS[name].paper_hv["mse"], color="grey", linestyle=":", label="paper PRMORL MSE (1e6 steps)"
                )
            axis.set_xlabel(xlabel)
        axes[0].set_ylabel(f"Hv ({unit:.0e})")
        axes[0].legend(fontsize=7)
        figure.suptitle(f"{name}: Hv over training (mean ± std over seeds)")
        figure.tight_layout()
        (args.out / "plots").mkdir(parents=True, exist_ok=True)
        figure.savefig(args.out / "plots" / f"{name}.png", dpi=100)
        plt.close(figure)


def plot_fronts(cells: list[dict[str, Any]], datasets: dict[str, MODataset], args: argparse.Namespace) -> None:
    """
    Each method's front at its last checkpoint (lowest seed; PRMORL adapted where it was) over the data's own
    trajectory returns, as the paper's Figure 3: one figure per two-objective dataset, and for three objectives
    one per method (a 3-D view beside its three pairwise projections).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    from sb3_prmorl.plotting import plot_pareto_front

    methods = report_methods(cells)
    (args.out / "plots").mkdir(parents=True, exist_ok=True)
    for name, dataset in datasets.items():
        chosen: dict[str, dict[str, Any]] = {}
        for cell in sorted(cells, key=lambda c: c["seed"]):
            if cell["dataset"] == name and cell["method"] not in chosen:
                chosen[cell["method"]] = cell
        if dataset.n_objectives == 3:
            for method, cell in chosen.items():
                point = cell["checkpoints"][-1]
                returns = np.asarray(point[main_variant(cell)]["mean_returns"])
                figure = plot_pareto_front(
                    returns,
                    checkpoint_preferences(point, 3),
                    dataset.trajectory_returns(),
                    path=args.out / "plots" / f"{name}_{method}_front.png",
                    title=f"{name}: {methods[method].label} (seed {cell['seed']}, step {point['step']})",
                )
                plt.close(figure)
            continue
        if dataset.n_objectives != 2:
            continue
        figure, axis = plt.subplots(figsize=(6, 4.5))
        axis.scatter(*dataset.trajectory_returns().T, s=4, c="0.75", linewidths=0, label="data (trajectory returns)")
        for method, cell in chosen.items():
            point = cell["checkpoints"][-1]
            returns = np.asarray(point[main_variant(cell)]["mean_returns"])
            label = f"{methods[method].label} (seed {cell['seed']}, step {point['step']})"
            axis.plot(*returns.T, marker="o", markersize=2.5, linewidth=0.8, label=label)
        axis.set_xlabel("objective 1")
        axis.set_ylabel("objective 2")
        axis.legend(fontsize=7)
        axis.set_title(f"{name}: fronts over the data")
        figure.tight_layout()
        figure.savefig(args.out / "plots" / f"{name}_fronts.png", dpi=100)
        plt.close(figure)


# --- main -----------------------------------------------------------------------------------------------------


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--pgmorl", type=Path, help="PGMORL policies folder (to collect data not yet cached)")
    parser.add_argument(
        "--datasets", nargs="+", default=["halfcheetah-amateur", "swimmer-amateur"], choices=list(DATASETS)
    )
    parser.add_argument("--methods", nargs="+", default=["mse", "bcp", "morvs"], choices=list(METHODS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--checkpoints", nargs="+", type=int, default=list(DEFAULT_CHECKPOINTS))
    parser.add_argument("--n-trajectories", type=int, default=1000)
    parser.add_argument("--episodes", type=int, default=5, help="episodes per preference")
    parser.add_argument("--preferences", type=int, help="evenly spaced preferences of the grid (default: all 101)")
    parser.add_argument(
        "--divisions",
        type=int,
        help="lattice divisions of the grid (default: 100 for 2 objectives, 13 for 3; 24: 325 "
        "preferences); give such cells their own --out",
    )
    parser.add_argument("--no-adapt", action="store_true", help="PRMORL: evaluate the fixed w_bc front only")
    parser.add_argument("--intermediate-adapt-preferences", type=int, default=21)
    parser.add_argument("--diffusion-candidates", type=int, default=5, help="at intermediate checkpoints")
    parser.add_argument("--diffusion-final-candidates", type=int, default=50, help="at the last checkpoint")
    parser.add_argument(
        "--diffusion-adapt-candidates", type=int, help="while adapting w_bc (default: as the evaluation)"
    )
    parser.add_argument("--max-steps", type=int, help="cut episodes after this many steps (smoke runs only)")
    add_thread_option(parser)
    parser.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="run the cells as Ray tasks (the sb3-prmorl[ray] extra), each reserving --threads CPUs, on the cluster "
        "whose head is at ADDRESS (host:port, 'auto'; 'local': a Ray started for this run); cells then run whole",
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument(
        "--table", type=Path, help=f"the table (default: {DEFAULT_TABLE} for the default --out, else <out>/table.md)"
    )
    parser.add_argument("--cache", type=Path, default=Path("benchmarks/cache/learning_curves"), help="model files")
    parser.add_argument("--cache-data", type=Path, default=Path("benchmarks/cache"), help="dataset cache")
    parser.add_argument("--allow-dirty", action="store_true", help="run on a library tree with uncommitted changes")
    parser.add_argument("--report", action="store_true", help="only rebuild the summary, plots and table")
    args = parser.parse_args()
    args.checkpoints = sorted(set(args.checkpoints))
    args.table = table_path(args.out, args.table)
    if args.report:
        report(args)
        return
    require_clean_tree(args.allow_dirty)
    args.cache.mkdir(parents=True, exist_ok=True)
    protocol = Protocol(
        checkpoints=tuple(args.checkpoints),
        episodes=args.episodes,
        preferences=args.preferences,
        divisions=args.divisions,
        adapt=not args.no_adapt,
        intermediate_adapt_preferences=args.intermediate_adapt_preferences,
        diffusion_candidates=args.diffusion_candidates,
        diffusion_final_candidates=args.diffusion_final_candidates,
        diffusion_adapt_candidates=args.diffusion_adapt_candidates,
        threads=args.threads,
        max_steps=args.max_steps,
    )
    store = CellStore(args.out / "cells")
    datasets = {name: load_named_dataset(name, args) for name in args.datasets}
    fingerprints = {name: dataset.fingerprint() for name, dataset in datasets.items()}
    tasks = [
        CellTask(
            name=f"{name}_{method}_s{seed}",
            dataset=name,
            method=method,
            seed=seed,
            env_id=DATASETS[name].env_id,
            model_kwargs=model_kwargs(method, DATASETS[name], args.diffusion_candidates),
            protocol=protocol,
            ref_point=DATASETS[name].ref_point,
            data_fingerprint=fingerprints[name],
        )
        for name in args.datasets
        for method in args.methods
        for seed in args.seeds
    ]
    stored = {task.name: store.load(task.name) for task in tasks}
    pending = [task for task in tasks if not task.is_complete(stored[task.name])]
    elsewhere = cells_on_other_data(tasks, stored, store)
    print(f"{len(tasks) - len(pending)} of {len(tasks)} cells complete; {len(pending)} to run", flush=True)
    if elsewhere:
        print(f"complete, but made on other data: {', '.join(elsewhere)}", flush=True)
    if args.ray:
        run_on_cluster(pending, datasets, store, args.ray)
    else:
        run_cells(pending, datasets, lambda task, data: run_resumable(task, data, store, args.cache), lambda *_: None)
    report(args)


if __name__ == "__main__":
    main()
