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
and ``<out>/table.md`` (each cell at the largest budget all its seeds reached) from the cells alone
(``benchmarks/curve_report.py``).

Datasets and methods come from the benchmark core's registries (``benchmarks/core.py``): the D4MORL-style sets,
their gap variants, and the MOSB-style single-preference sets (``mosb-halfcheetah-medium``, ...; made by
``benchmarks/make_mosb_datasets.py``, on which PRMORL trains at every preference, theta 1, with the paper's eta).

A dataset name may carry a preference-gap variant (``halfcheetah-amateur-gapped``, ``...-narrow``;
:func:`sb3_prmorl.data.preference_gap_variant`): its report adds the EU over the evaluation preferences inside the
gaps and outside them. ``--preferences N`` and ``--no-adapt`` make a cheaper screening protocol (N evenly spaced
preferences of the grid; the fixed-w_bc front only); give such cells their own ``--out`` (their report and table
then go there).

Usage::

    nohup python benchmarks/learning_curves.py --pgmorl /work/shared/pgmorl --datasets halfcheetah-amateur \\
        --methods mse bcp --seeds 0 1 2 &                          # fills cells; rerun to resume
    python benchmarks/learning_curves.py --report                  # summary, plots and table from the cells
    python benchmarks/learning_curves.py --datasets mosb-halfcheetah-medium --methods mse bcp \\
        --checkpoints 10000 20000 --out benchmarks/results/mosb_first_files
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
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
    code_version,
    evenly_spaced,
    front_metrics,
    grid_subset,
    made_on_other_data,
    model_kwargs,
    provenance,
    require_clean_tree,
    run_cells,
    utc_now,
)
from curve_report import DEFAULT_OUT, load_named_dataset, report, table_path
from stable_baselines3.common.callbacks import BaseCallback

from sb3_prmorl import PRMORL
from sb3_prmorl.data import MODataset
from sb3_prmorl.evaluation import evaluate_pareto_front

DEFAULT_CHECKPOINTS = (2_500, 5_000, 10_000, 20_000)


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


#: Gradient steps between two rows of a cell's training log (``learn``'s default ``log_interval``, whose window the
#: logger's running means cover).
TRAIN_LOG_EVERY = 1000


class TrainingLog(BaseCallback):
    """
    Keep the logger's running means of the ``train/*`` values (critic loss, mean Q, actor and BC losses, lambda)
    every ``every`` gradient steps, before ``learn`` dumps and clears them: a cell's Q-value log.

    :param rows: the list to append ``{"step": ..., "q_mean": ..., ...}`` rows to
    :param every: gradient steps between two rows (a divisor of ``learn``'s ``log_interval``, so each row is the
        mean over the steps since the last)
    """

    def __init__(self, rows: list[dict[str, float]], every: int = TRAIN_LOG_EVERY) -> None:
        super().__init__()
        self.rows, self.every = rows, every

    def _on_step(self) -> bool:
        if self.model.num_timesteps % self.every == 0:
            values = {
                key.removeprefix("train/"): float(value)
                for key, value in self.model.logger.name_to_value.items()
                if key.startswith("train/") and key != "train/n_updates"
            }
            if values:
                self.rows.append({"step": int(self.model.num_timesteps), **values})
        return True


def train_cell(
    task: CellTask,
    dataset: MODataset,
    resume: tuple[dict[str, Any], Any] | None = None,
    on_checkpoint: Callable[[dict[str, Any], Any], None] | None = None,
    train_log_every: int = TRAIN_LOG_EVERY,
) -> dict[str, Any]:
    """
    Train one cell through its checkpoints, evaluating at each; returns the cell (what its JSON holds), its
    training log (:class:`TrainingLog`) under ``"train_log"``.

    :param task: the cell
    :param dataset: its training data
    :param resume: a stored cell and its model, to go on from their last checkpoint
    :param on_checkpoint: ``(cell, model)`` after each checkpoint (to store both)
    :param train_log_every: gradient steps between two rows of the training log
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
        # What the library chose from the data (theta, eta, actor settings), which a method of library defaults
        # leaves to the version that trained it.
        if getattr(model, "settings_from_data", None) is not None:
            cell["settings_from_data"] = model.settings_from_data
    if resume is not None and task.lacks_final_adaptation(cell["checkpoints"]):
        complete_final_adaptation(model, task, cell)
        if on_checkpoint is not None:
            on_checkpoint(cell, model)
    code = code_version()  # a resumed cell's later checkpoints may come from newer code than its first
    done = [point["step"] for point in cell["checkpoints"]]
    training_log = TrainingLog(cell.setdefault("train_log", []), train_log_every)
    for step in (step for step in protocol.checkpoints if step > max(done, default=0)):
        load, timer = os.getloadavg()[0], Timer()
        with timer:
            model.learn(step - model.num_timesteps, callback=training_log, reset_num_timesteps=False)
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
    parser.add_argument("--table", type=Path, help="the table (default: <out>/table.md)")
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
