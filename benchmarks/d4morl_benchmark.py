"""
D4MORL-style benchmark: PRMORL (Diffusion, CVAE, MSE) and the baselines (BC(P), MO-CQL, MORvS(P)) on datasets
regenerated from the PGMORL policies, evaluated with the paper's protocol, as the paper's Table 1.

Datasets: ``MO-HalfCheetah-v2`` and ``MO-Swimmer-v2``, amateur and expert, PEDA's uniform preferences. Each is
the first ``--n-trajectories`` trajectories of a cached collection in ``--cache`` (the files that
``benchmarks/d4morl_datasets.py`` writes, ``<env>_<n>_<quality>_uniform.h5``); a missing file is collected with
:func:`sb3_prmorl.data.collect_d4morl` and cached.

Protocol (Section 5): 101 preferences, 5 episodes each from random resets, hypervolume against the origin,
sparsity and expected utility. PRMORL is evaluated with the fixed ``w_bc = default_bc_weight`` and, for the
``--adapt-methods``, again after Regularization Weight Adaptation (``model.adapt_weight``, N = 3 iterations of
K = 10 trajectories).

The default budget (:data:`DEFAULT_STEPS` gradient steps, MO-CQL fewer, :data:`DEFAULT_TRAJECTORIES`
trajectories, one seed, Diffusion acting with :data:`DEFAULT_DIFFUSION_CANDIDATES` candidates and not adapted)
was chosen from measured cells to finish in about an hour on a shared 2-core CPU; the options scale it to the
paper's.

A cell is one (dataset, method, seed) at one budget. Each finished cell leaves one ``ParetoFrontResult`` JSON per
variant in ``<out>/cells/`` (its ``metadata`` holds the machine, budget, timings and the command) and a plot in
``<out>/plots/``; finished cells are never recomputed, so an interrupted run loses at most the cells in progress.
The table (``--table``) is rebuilt from the cell files after every cell.

``--ray ADDRESS`` runs the cells as Ray tasks (the ``sb3-prmorl[ray]`` extra) on the cluster at ``ADDRESS``
(``host:port`` of its head, ``auto``) or, with ``local``, on a Ray started for this run. A task reserves as many
CPUs as the cell's ``--torch-threads`` and runs torch on that many threads. A task lost to a dead worker process or
node is run again (:data:`RAY_MAX_RETRIES` times at most); one that raises is not, and the sweep fails after the
other cells are stored. The rule that keeps every cell written once and whole, however often its task ran:

- only the driver (this process) writes cell files; a task returns its results and writes nothing, so a task run
  twice (a retry, or Ray rebuilding a lost result) is stored once;
- each file is written to a temporary file and hard-linked to its name, which fails where the name exists: a file
  is never replaced or seen half-written;
- a cell is complete when all its variants' files exist; a complete cell is neither run nor stored again, and the
  files of an incomplete one (a store cut off between its variants) are removed before it is run again.

One sweep writes a results folder at a time; a second one on the same folder skips the cells complete when it
starts and, failing to link a file the first has written, keeps the first's.

Usage::

    nice python benchmarks/d4morl_benchmark.py --pgmorl /work/shared/pgmorl            # the default budget
    python benchmarks/d4morl_benchmark.py --pgmorl /work/shared/pgmorl --steps 1000000 --method-steps \\
        --seeds 0 1 2 --n-trajectories 2000 --diffusion-candidates 50 --adapt-methods diffusion cvae mse  # the paper's
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from core import DATASETS as CORE_DATASETS
from core import METHODS as CORE_METHODS
from core import PAPER_HV, code_version, format_value, load_d4morl_dataset, machine_info, model_kwargs

from sb3_prmorl._io import write_text_atomic, write_text_exclusive
from sb3_prmorl.cli import behaviour_row
from sb3_prmorl.data import MODataset
from sb3_prmorl.evaluation import ParetoFrontResult, evaluate_pareto_front

#: The paper's columns, in its order: base methods of the core's registry.
TABLE_METHODS = ("bcp", "mocql", "morvs", "diffusion", "cvae", "mse")

#: Method name -> (label in the table, model class name, policy), from the core's registry (names travel to Ray
#: workers, classes do not).
METHODS: dict[str, tuple[str, str, str]] = {
    name: (CORE_METHODS[name].label.removeprefix("PRMORL "), CORE_METHODS[name].model_class.__name__,
           CORE_METHODS[name].policy)
    for name in TABLE_METHODS
}  # fmt: skip

#: The classes a cell can train, by the name a :class:`CellSpec` carries.
MODEL_CLASSES: dict[str, type] = {CORE_METHODS[name].model_class.__name__: CORE_METHODS[name].model_class
                                  for name in TABLE_METHODS}  # fmt: skip

#: The D4MORL-style datasets of the core's registry: name -> (env id, PGMORL folder, quality).
DATASETS: dict[str, tuple[str, str, str]] = {
    name: (data.env_id, *data.source)
    for name, data in CORE_DATASETS.items()
    if data.paper_data.startswith("d4morl-") and data.gap_variant is None
}

#: The default budget: chosen from measured cells so that the whole default run fits about an hour here.
DEFAULT_STEPS = 1500
DEFAULT_TRAJECTORIES = 1000
#: Per-method step budgets that replace ``--steps``: MO-CQL's penalty scores 30 sampled actions per state and
#: trained at 1.6 steps/s here (PRMORL MSE: 19, BC(P): 50).
DEFAULT_METHOD_STEPS = {"mocql": 400}
#: Diffusion acting samples this many actions per state (the paper 50): 505 states x 50 candidates x 5 denoising
#: steps took 2.4 s per time step here, 20 minutes per front.
DEFAULT_DIFFUSION_CANDIDATES = 5
#: PRMORL methods adapted by default: Diffusion's adaptation (3,030 episodes) would take hours here.
DEFAULT_ADAPT_METHODS = ("cvae", "mse")

#: How often Ray runs a cell's task again after its worker process or node died (not after an error it raised).
RAY_MAX_RETRIES = 3

#: The unit the table writes each env's hypervolume in (the paper's).
HV_UNITS = {"MO-HalfCheetah-v2": 1e6, "MO-Swimmer-v2": 1e4}


@dataclass(frozen=True)
class CellSpec:
    """
    Everything one cell needs besides its dataset: picklable, so it can travel to a Ray worker.

    :param name: the cell's file stem (dataset, method, budget and seed)
    :param dataset: the dataset's name in the table
    :param method: the method's name (a key of the benchmark's methods)
    :param model_class: a key of :data:`MODEL_CLASSES`
    :param policy: the policy alias
    :param model_kwargs: further constructor arguments (theta, eta, ...)
    :param env_id: the env to evaluate in
    :param steps: gradient steps
    :param seed: seed of training, evaluation and adaptation
    :param n_episodes: episodes per preference
    :param adapt: run weight adaptation and evaluate again (PRMORL only)
    :param adapt_iterations: N of Algorithm 2
    :param adapt_trajectories: K of Algorithm 2
    :param max_steps: cut evaluation episodes after this many steps (smoke tests); ``None``: the env's limit
    :param torch_threads: torch threads of the process that runs the cell; ``None``: leave them
    :param metadata: written into every result of the cell (budget, command, machine ...)
    """

    name: str
    dataset: str
    method: str
    model_class: str
    policy: str
    model_kwargs: dict[str, Any]
    env_id: str
    steps: int
    seed: int
    n_episodes: int = 5
    adapt: bool = False
    adapt_iterations: int = 3
    adapt_trajectories: int = 10
    max_steps: int | None = None
    torch_threads: int | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def variants(self) -> tuple[str, ...]:
        """The results the cell writes: PRMORL's ``fixed`` (and ``adapted``) w_bc, one ``front`` for a baseline."""
        if self.model_class != "PRMORL":
            return ("front",)
        return ("fixed", "adapted") if self.adapt else ("fixed",)

    def result_path(self, out: Path, variant: str) -> Path:
        """The JSON file of one variant."""
        return out / "cells" / f"{self.name}.{variant}.json"

    def is_done(self, out: Path) -> bool:
        """Whether every variant's file exists (the cell is complete)."""
        return all(self.result_path(out, variant).is_file() for variant in self.variants)

    def stored_files(self, out: Path) -> list[Path]:
        """The variant files that exist (of an incomplete cell: a store cut off between its variants)."""
        return [path for variant in self.variants if (path := self.result_path(out, variant)).is_file()]


def run_cell(spec: CellSpec, dataset: MODataset) -> dict[str, dict[str, Any]]:
    """
    Train one method on one dataset and evaluate it; returns each variant's ``ParetoFrontResult.to_dict()``.

    :param spec: the cell
    :param dataset: its training data
    """
    if spec.torch_threads is not None:
        th.set_num_threads(spec.torch_threads)
    started = time.perf_counter()
    load_start = os.getloadavg()
    model = MODEL_CLASSES[spec.model_class](
        spec.policy, dataset=dataset, seed=spec.seed, device="cpu", **spec.model_kwargs
    )
    model.learn(spec.steps)
    train_seconds = time.perf_counter() - started
    timings: dict[str, float] = {"train_seconds": train_seconds, "train_steps_per_second": spec.steps / train_seconds}
    evaluation = {"n_episodes": spec.n_episodes, "seed": spec.seed, "max_steps": spec.max_steps}

    def evaluate() -> ParetoFrontResult:
        begin = time.perf_counter()
        result = evaluate_pareto_front(model, spec.env_id, **evaluation)
        result.metadata["evaluation_seconds"] = time.perf_counter() - begin
        return result

    results = {spec.variants[0]: evaluate()}
    if spec.adapt:
        begin = time.perf_counter()
        model.adapt_weight(
            spec.env_id,
            n_iterations=spec.adapt_iterations,
            n_trajectories=spec.adapt_trajectories,
            seed=spec.seed + 1,
            max_steps=spec.max_steps,
        )
        timings["adaptation_seconds"] = time.perf_counter() - begin
        results["adapted"] = evaluate()
    timings["cell_seconds"] = time.perf_counter() - started
    out = {}
    for variant, result in results.items():
        result.metadata.update(spec.metadata)
        result.metadata.update(
            cell=spec.name,
            dataset=spec.dataset,
            method=spec.method,
            variant=variant,
            policy=spec.policy,
            model_kwargs=spec.model_kwargs,
            steps=spec.steps,
            seed=spec.seed,
            timings=timings,
            load_average_start=list(load_start),
            load_average_end=list(os.getloadavg()),
            machine=machine_info(),
            finished_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        )
        out[variant] = result.to_dict()
    return out


def store_cell(spec: CellSpec, results: dict[str, dict[str, Any]], out: Path, dataset: MODataset | None) -> bool:
    """
    Write a finished cell's plots and JSON files unless the cell is complete already (see the module's rule).

    :param spec: the cell
    :param results: what :func:`run_cell` returned for it
    :param out: the results folder
    :param dataset: its training data, drawn in the plots; ``None``: no plots
    :return: whether this call wrote the cell (``False``: another writer had, and its files are kept)
    """
    if spec.is_done(out):
        return False
    for variant in spec.variants:
        result = ParetoFrontResult.from_dict(results[variant])
        if dataset is not None:
            try:
                result.plot(out / "plots" / f"{spec.name}.{variant}.png", dataset=dataset)
            except ImportError as error:  # matplotlib is an optional extra
                print(f"no plot for {spec.name}: {error}", flush=True)
    # all() stops at the first file another writer holds: that writer wrote (or is writing) the whole cell.
    return all(
        write_text_exclusive(spec.result_path(out, variant), json.dumps(results[variant], indent=1))
        for variant in spec.variants
    )


def run_cells(
    specs: Sequence[CellSpec],
    datasets: dict[str, MODataset],
    out: Path,
    on_done: Callable[[], None],
    ray_address: str | None = None,
    runner: Callable[[CellSpec, MODataset], dict[str, dict[str, Any]]] = run_cell,
) -> None:
    """
    Run every incomplete cell, in this process or as Ray tasks, storing each as it finishes.

    :param specs: the cells
    :param datasets: the training data by dataset name
    :param out: the results folder
    :param on_done: called after each stored cell (rebuilds the table)
    :param ray_address: a Ray cluster address (``"auto"``, ``"host:port"``, ``"ray://host:10001"``) or ``"local"``
        (start a Ray for this run); ``None``: in this process
    :param runner: what runs one cell: :func:`run_cell`, or a wrapper around it (that logs each attempt, say)
    :raises SystemExit: a cell's Ray task raised or ran out of retries (after the other cells are stored)
    """
    pending = [spec for spec in specs if not spec.is_done(out)]
    print(f"{len(specs) - len(pending)} of {len(specs)} cells already done; {len(pending)} to run", flush=True)
    for spec in pending:
        for path in spec.stored_files(out):
            print(f"removing {path}: its cell was not stored whole", flush=True)
            path.unlink()

    def store(spec: CellSpec, results: dict[str, dict[str, Any]]) -> None:
        if not store_cell(spec, results, out, datasets[spec.dataset]):
            print(f"  {spec.name}: stored by another writer meanwhile; kept its files", flush=True)
            return
        report_cell(spec, results)
        on_done()

    if ray_address is None:
        for index, spec in enumerate(pending):
            print(f"[{index + 1}/{len(pending)}] {spec.name} ...", flush=True)
            store(spec, runner(spec, datasets[spec.dataset]))
        return
    try:
        import ray
    except ImportError as error:
        raise SystemExit("--ray needs Ray: pip install 'sb3-prmorl[ray]'") from error
    failed = []
    ray.init(address=ray_address)
    try:
        # Ship this module's code (CellSpec, run_cell) and the core's with the tasks: workers need sb3_prmorl, not
        # benchmarks/.
        for module in ("core", __name__):
            if module != "__main__":
                ray.cloudpickle.register_pickle_by_value(sys.modules[module])
        # retry_exceptions=False: a dead worker or node is retried, an error the cell raised is not.
        remote = ray.remote(max_retries=RAY_MAX_RETRIES, retry_exceptions=False)(runner)
        refs = {name: ray.put(datasets[name]) for name in {spec.dataset for spec in pending}}
        running = {
            remote.options(num_cpus=spec.torch_threads or 1).remote(spec, refs[spec.dataset]): spec for spec in pending
        }
        while running:
            (ready,), _ = ray.wait(list(running), num_returns=1)
            spec = running.pop(ready)
            try:
                results = ray.get(ready)
            except ray.exceptions.RayError as error:
                print(f"  {spec.name} failed: {error}", flush=True)
                failed.append(spec.name)
                continue
            store(spec, results)
    finally:
        ray.shutdown()
    if failed:
        raise SystemExit(f"{len(failed)} cell(s) failed: {', '.join(failed)}")


def report_cell(spec: CellSpec, results: dict[str, dict[str, Any]]) -> None:
    """Print one line per variant of a finished cell."""
    for variant, result in results.items():
        timings = result["metadata"]["timings"]
        print(
            f"  {spec.name} {variant}: Hv {result['hypervolume']:.4g} Sp {result['sparsity']:.4g} "
            f"EU {result['expected_utility']:.4g} | train {timings['train_seconds']:.0f} s "
            f"({timings['train_steps_per_second']:.1f} steps/s), eval {result['metadata']['evaluation_seconds']:.0f} s"
            + (f", adapt {timings['adaptation_seconds']:.0f} s" if "adaptation_seconds" in timings else ""),
            flush=True,
        )


# --- data -----------------------------------------------------------------------------------------------------


# --- the table ------------------------------------------------------------------------------------------------


def load_results(out: Path, specs: Iterable[CellSpec]) -> dict[tuple[str, str, str], list[ParetoFrontResult]]:
    """Finished results by (dataset, method, variant), one per seed."""
    table: dict[tuple[str, str, str], list[ParetoFrontResult]] = {}
    for spec in specs:
        if spec.is_done(out):
            for variant in spec.variants:
                result = ParetoFrontResult.from_json(spec.result_path(out, variant))
                table.setdefault((spec.dataset, spec.method, variant), []).append(result)
    return table


def columns(methods: Sequence[str], labels: dict[str, str], adapt_methods: Iterable[str]) -> list[tuple[str, str, str]]:
    """(method, variant, header) of each result column; PRMORL methods get a fixed (and an adapted) column."""
    out = []
    adapted = set(adapt_methods)
    for method in methods:
        if METHODS_PRMORL.get(method, False):
            out.append((method, "fixed", f"{labels[method]} (w_bc fixed)"))
            if method in adapted:
                out.append((method, "adapted", f"{labels[method]} (adapted)"))
        else:
            out.append((method, "front", labels[method]))
    return out


#: Which methods are PRMORL (fixed and adapted columns).
METHODS_PRMORL = {name: model_class == "PRMORL" for name, (_, model_class, _) in METHODS.items()}


def metric_tables(
    results: dict[tuple[str, str, str], list[ParetoFrontResult]],
    dataset_rows: Sequence[tuple[str, str, MODataset, float]],
    methods: Sequence[str],
    labels: dict[str, str],
    adapt_methods: Iterable[str] = (),
    behaviour_label: str = "B",
) -> list[str]:
    """
    Markdown tables of Hv, Sp and EU: one row per dataset, the behaviour front first.

    :param results: from :func:`load_results`
    :param dataset_rows: (name, row label, dataset, hypervolume unit) per dataset
    :param methods: the method columns
    :param labels: column label per method
    :param adapt_methods: the PRMORL methods with an adapted column
    :param behaviour_label: the behaviour column's name (B in Table 1, D in Table 2)
    """
    cols = columns(methods, labels, adapt_methods)
    lines: list[str] = []
    for metric, key in (("Hv", "hypervolume"), ("Sp", "sparsity"), ("EU", "expected_utility")):
        lines += [f"### {metric}", ""]
        lines.append("| dataset | " + " | ".join([behaviour_label, *(header for _, _, header in cols)]) + " |")
        lines.append("| --- " * (len(cols) + 2) + "|")
        for name, label, dataset, unit in dataset_rows:
            _, hv, sp, _ = behaviour_row(dataset, np.zeros(dataset.n_objectives))
            scale = unit if metric == "Hv" else 1.0
            behaviour = {"Hv": format_value([hv], scale), "Sp": format_value([sp]), "EU": "-"}[metric]
            cells = [
                format_value([getattr(r, key) for r in results.get((name, method, variant), [])], scale)
                for method, variant, _ in cols
            ]
            lines.append(f"| {label} | " + " | ".join([behaviour, *cells]) + " |")
        lines.append("")
    return lines


def timing_table(results: dict[tuple[str, str, str], list[ParetoFrontResult]]) -> list[str]:
    """Per cell: train steps/s, training, evaluation and adaptation seconds, load average, finish time."""
    lines = [
        "| cell | steps | train s | steps/s | eval s (per front) | adapt s | load avg (start) | finished (UTC) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    seen = set()
    for (_, _, _), runs in sorted(results.items()):
        for result in runs:
            meta = result.metadata
            if meta["cell"] in seen:
                continue
            seen.add(meta["cell"])
            timings = meta["timings"]
            adapt = timings.get("adaptation_seconds")
            lines.append(
                f"| {meta['cell']} | {meta['steps']} | {timings['train_seconds']:.0f} | "
                f"{timings['train_steps_per_second']:.1f} | {meta['evaluation_seconds']:.0f} | "
                f"{'-' if adapt is None else f'{adapt:.0f}'} | {meta['load_average_start'][0]:.1f} | "
                f"{meta['finished_utc']} |"
            )
    return lines


def table_document(
    title: str,
    budget: dict[str, Any],
    specs: Sequence[CellSpec],
    out: Path,
    results: dict[tuple[str, str, str], list[ParetoFrontResult]],
    dataset_rows: Sequence[tuple[str, str, MODataset, float]],
    methods: Sequence[str],
    about: Sequence[str],
    after: Sequence[str],
    behaviour_label: str = "B",
) -> list[str]:
    """
    The markdown of a results table: title, budget, the cells' commands, machine, the Hv / Sp / EU tables,
    ``after`` (comparisons with the paper), then every cell's timings and the missing cells.

    :param title: the first line
    :param budget: the budget dict of the cells
    :param specs: every cell of the benchmark
    :param out: the results folder
    :param results: from :func:`load_results`
    :param dataset_rows: see :func:`metric_tables`
    :param methods: the method columns
    :param about: lines on the units and the behaviour column, before the tables
    :param after: lines after the tables
    :param behaviour_label: the behaviour column's name
    """
    labels = {name: label for name, (label, _, _) in METHODS.items()}
    commands = sorted({run.metadata.get("command", "?") for runs in results.values() for run in runs})
    missing = missing_cells(specs, out)
    cell_seconds = {run.metadata["cell"]: run.metadata["timings"]["cell_seconds"] for runs in results.values()
                    for run in runs}  # fmt: skip
    finished = sorted(run.metadata["finished_utc"] for runs in results.values() for run in runs)
    loads = [run.metadata["load_average_start"][0] for runs in results.values() for run in runs]
    load = f"1-minute load average {min(loads):.1f}-{max(loads):.1f} at the cells' starts" if loads else "no cell run"
    wall = (
        f"Wall time: {sum(cell_seconds.values()) / 60:,.1f} min in {len(cell_seconds)} cells (training, evaluation "
        f"and adaptation; the last finished at {finished[-1]})."
        if finished
        else "Wall time: no cell finished yet."
    )
    return [
        title,
        "",
        budget_text(budget, specs, out),
        "",
        wall,
        "",
        "Command of the cells: " + (", ".join(f"`{c}`" for c in commands) if commands else "none finished") + ".",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPU cores shared with other "
        f"jobs ({load}), no GPU, torch {th.__version__}, {th.get_num_threads()} torch "
        f"thread(s). Each cell's times, load average and finish time are in the last table and in its JSON "
        f"(`{out}/cells/<cell>.<variant>.json`, `metadata`); its plot is `{out}/plots/<cell>.<variant>.png`.",
        "",
        *about,
        "",
        f"PRMORL is evaluated with the fixed w_bc = 0.5 and, for {', '.join(budget['adapt_methods']) or 'none'}, "
        "again after Regularization Weight Adaptation (Algorithm 2). Mean ± std over seeds where there are "
        "several; `-` is a cell not run (yet).",
        "",
        *metric_tables(results, dataset_rows, methods, labels, budget["adapt_methods"], behaviour_label),
        *after,
        "",
        "### Cells",
        "",
        *timing_table(results),
        "",
        "Missing cells: " + (", ".join(missing) if missing else "none") + ".",
        "",
    ]


def missing_cells(specs: Sequence[CellSpec], out: Path) -> list[str]:
    """The names of the cells without results."""
    return [spec.name for spec in specs if not spec.is_done(out)]


# --- main -----------------------------------------------------------------------------------------------------


def d4morl_model_kwargs(method: str, dataset: str, diffusion_candidates: int) -> dict[str, Any]:
    """The core's settings for the method on a D4MORL-style set (the library's defaults)."""
    return model_kwargs(method, CORE_DATASETS[dataset], diffusion_candidates)


def method_steps(args: argparse.Namespace, method: str) -> int:
    """The gradient steps of a method: its ``--method-steps`` entry, else ``--steps``."""
    return int(args.method_steps.get(method, args.steps))


def parse_method_steps(values: Sequence[str]) -> dict[str, int]:
    """``["mocql=400"]`` -> ``{"mocql": 400}``."""
    out = {}
    for value in values:
        method, sep, steps = value.partition("=")
        if not sep or method not in METHODS or not steps.isdigit():
            raise argparse.ArgumentTypeError(f"--method-steps wants METHOD=STEPS with METHOD in {list(METHODS)}")
        out[method] = int(steps)
    return out


def build_specs(
    args: argparse.Namespace,
    datasets: Sequence[tuple[str, str, str]],
    model_kwargs: Callable[[str, str], dict[str, Any]],
    metadata: dict[str, Any],
) -> list[CellSpec]:
    """
    One cell per dataset x method x seed, named by dataset, method, data tag, budget and seed.

    :param args: the parsed common arguments (:func:`add_common_arguments`) with ``methods``
    :param datasets: (name, env id, data tag for the cell names) per dataset
    :param model_kwargs: ``(dataset name, method) -> constructor arguments``
    :param metadata: written into every result (command, budget ...)
    """
    specs = []
    for name, env_id, tag in datasets:
        for method in args.methods:
            _, model_class, policy = METHODS[method]
            for seed in args.seeds:
                specs.append(
                    CellSpec(
                        name=f"{name}_{method}_{tag}_steps{method_steps(args, method)}"
                        + (f"_c{args.diffusion_candidates}" if policy == "DiffusionPolicy" else "")
                        + ("" if args.max_steps is None else f"_max{args.max_steps}")
                        + f"_s{seed}",
                        dataset=name,
                        method=method,
                        model_class=model_class,
                        policy=policy,
                        model_kwargs=model_kwargs(name, method),
                        env_id=env_id,
                        steps=method_steps(args, method),
                        seed=seed,
                        n_episodes=args.episodes,
                        adapt=model_class == "PRMORL" and method in args.adapt_methods,
                        adapt_iterations=args.adapt_iterations,
                        adapt_trajectories=args.adapt_trajectories,
                        max_steps=args.max_steps,
                        torch_threads=args.torch_threads,
                        metadata=metadata,
                    )
                )
    return specs


def common_budget(args: argparse.Namespace, **extra: Any) -> dict[str, Any]:
    """
    Apply the common arguments (torch threads, ``--method-steps`` parsed in place) and return the budget dict
    that the table header states and every cell records.

    :param args: the parsed :func:`add_common_arguments`
    :param extra: benchmark-specific budget entries
    """
    th.set_num_threads(args.torch_threads)
    args.method_steps = parse_method_steps(args.method_steps)
    keys = ("steps", "method_steps", "seeds", "episodes", "adapt_iterations", "adapt_trajectories", "adapt_methods",
            "diffusion_candidates", "max_steps", "torch_threads")  # fmt: skip
    return {**{key: getattr(args, key) for key in keys}, **extra}


def add_common_arguments(
    parser: argparse.ArgumentParser, steps: int, n_trajectories: int, method_steps: dict[str, int] | None = None
) -> None:
    """
    The options both benchmarks share.

    :param parser: the parser to extend
    :param steps: the default ``--steps``
    :param n_trajectories: the default ``--n-trajectories``
    :param method_steps: the default ``--method-steps``; ``None``: :data:`DEFAULT_METHOD_STEPS`
    """
    method_steps = DEFAULT_METHOD_STEPS if method_steps is None else method_steps
    parser.add_argument("--steps", type=int, default=steps, help=f"gradient steps per cell (default {steps})")
    parser.add_argument(
        "--method-steps",
        nargs="*",
        default=[f"{m}={n}" for m, n in method_steps.items()],
        help="per-method gradient steps replacing --steps, METHOD=STEPS (default "
        + " ".join(f"{m}={n}" for m, n in method_steps.items())
        + "; pass --method-steps alone for none)",
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="seeds (default 0; the paper: 0 1 2)")
    parser.add_argument(
        "--n-trajectories",
        type=int,
        default=n_trajectories,
        help=f"trajectories per dataset (default {n_trajectories})",
    )
    parser.add_argument("--episodes", type=int, default=5, help="evaluation episodes per preference (default 5)")
    parser.add_argument("--adapt-iterations", type=int, default=3, help="N of weight adaptation (default 3)")
    parser.add_argument("--adapt-trajectories", type=int, default=10, help="K of weight adaptation (default 10)")
    parser.add_argument(
        "--adapt-methods",
        nargs="*",
        default=list(DEFAULT_ADAPT_METHODS),
        help=f"PRMORL methods evaluated after weight adaptation too (default {' '.join(DEFAULT_ADAPT_METHODS)}; "
        "the others with the fixed w_bc only)",
    )
    parser.add_argument(
        "--diffusion-candidates",
        type=int,
        default=DEFAULT_DIFFUSION_CANDIDATES,
        help=f"actions the Diffusion policy samples per state when acting (default {DEFAULT_DIFFUSION_CANDIDATES}; "
        "the paper: 50)",
    )
    parser.add_argument(
        "--torch-threads",
        type=int,
        default=1,
        help="torch threads (default 1: on 2 shared cores, 2 threads ran MSE training 9x slower than 1)",
    )
    parser.add_argument("--max-steps", type=int, help="cut evaluation episodes (smoke tests only; default: the env's)")
    parser.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="run cells as Ray tasks, each reserving --torch-threads CPUs, on the cluster whose head is at ADDRESS "
        "(host:port, 'auto'; 'local': start a Ray for this run)",
    )
    parser.add_argument("--table-only", action="store_true", help="rebuild the table from the cell files and stop")


def budget_text(budget: dict[str, Any], specs: Sequence[CellSpec], out: Path) -> str:
    """One line that states the budget."""
    return (
        f"Budget: {budget['steps']:,} gradient steps per cell (the paper: 1e6)"
        + "".join(f", {m} {n:,}" for m, n in budget["method_steps"].items())
        + ", batch 256, "
        f"{budget['n_trajectories']} trajectories per dataset, seeds {budget['seeds']}; evaluation "
        f"{budget['episodes']} episodes x 101 preferences"
        + ("" if budget["max_steps"] is None else f" cut at {budget['max_steps']} steps (SMOKE TEST)")
        + f"; Diffusion acts with {budget['diffusion_candidates']} sampled actions per state (the paper: 50)"
        + (
            f"; weight adaptation N = {budget['adapt_iterations']}, K = {budget['adapt_trajectories']} for "
            + ", ".join(budget["adapt_methods"])
            if budget["adapt_methods"]
            else "; no weight adaptation"
        )
        + f". Cells finished: {sum(spec.is_done(out) for spec in specs)} of {len(specs)}."
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--pgmorl", type=Path, help="folder holding HalfCheetah-v2/ and Swimmer-v2/ (for collection)")
    parser.add_argument("--datasets", nargs="+", choices=list(DATASETS), default=list(DATASETS))
    parser.add_argument("--methods", nargs="+", choices=list(METHODS), default=list(METHODS))
    parser.add_argument("--cache", type=Path, default=Path("benchmarks/cache"), help="dataset cache folder")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/d4morl"), help="cell files and plots")
    parser.add_argument("--table", type=Path, default=Path("benchmarks/results/d4morl/table.md"))
    add_common_arguments(parser, steps=DEFAULT_STEPS, n_trajectories=DEFAULT_TRAJECTORIES)
    args = parser.parse_args()

    command = shlex.join(["python", *sys.argv])
    budget = common_budget(args, n_trajectories=args.n_trajectories)
    specs = build_specs(
        args,
        [(name, DATASETS[name][0], f"n{args.n_trajectories}") for name in args.datasets],
        lambda name, method: d4morl_model_kwargs(method, name, args.diffusion_candidates),
        {"command": command, "budget": budget, "benchmark": "d4morl", "code": code_version()},
    )
    datasets = {
        name: load_d4morl_dataset(*DATASETS[name], args.n_trajectories, args.pgmorl, args.cache)
        for name in args.datasets
    }
    labels = {name: label for name, (label, _, _) in METHODS.items()}
    started = time.perf_counter()

    def write_table() -> None:
        results = load_results(args.out, specs)
        cols = columns(args.methods, labels, budget["adapt_methods"])
        rows = [
            (name, f"{DATASETS[name][0].removeprefix('MO-')} {DATASETS[name][2]}", datasets[name],
             HV_UNITS[DATASETS[name][0]])
            for name in args.datasets
        ]  # fmt: skip
        paper = [
            "| dataset | B | " + " | ".join(labels[m] for m in args.methods) + " |",
            "| --- " * (len(args.methods) + 2) + "|",
        ]
        for name in args.datasets:
            values = [f"{PAPER_HV[name]['B']:.3g}", *(f"{PAPER_HV[name][m]:.3g}" for m in args.methods)]
            paper.append(
                f"| {DATASETS[name][0].removeprefix('MO-')} {DATASETS[name][2]} | " + " | ".join(values) + " |"
            )
        ratio = [
            "| dataset | B | " + " | ".join(header for _, _, header in cols) + " |",
            "| --- " * (len(cols) + 2) + "|",
        ]
        for name, label, dataset, unit in rows:
            behaviour_hv = behaviour_row(dataset, np.zeros(dataset.n_objectives))[1]
            cells = [f"{behaviour_hv / unit / PAPER_HV[name]['B']:.2f}"]
            for method, variant, _ in cols:
                runs = results.get((name, method, variant), [])
                hv = np.mean([run.hypervolume for run in runs]) / unit if runs else None
                cells.append("-" if hv is None else f"{hv / PAPER_HV[name][method]:.2f}")
            ratio.append(f"| {label} | " + " | ".join(cells) + " |")
        lines = table_document(
            "# D4MORL-style benchmark (the paper's Table 1)",
            budget,
            specs,
            args.out,
            results,
            rows,
            args.methods,
            [
                "Hv in units of 1e6 (HalfCheetah) and 1e4 (Swimmer), reference point 0; B is the dataset's own "
                "non-dominated trajectory returns (of the trajectories trained on).",
            ],
            [
                "### The paper's Table 1 (Hv; 1e6 gradient steps, D4MORL's 50,000-trajectory files, MuJoCo v2)",
                "",
                *paper,
                "",
                "### Our Hv over the paper's (same row and column)",
                "",
                *ratio,
                "",
                *COMPARISON_NOTES,
            ],
        )
        write_text_atomic(args.table, "\n".join(lines))

    if not args.table_only:
        run_cells(specs, datasets, args.out, write_table, args.ray)
    write_table()
    print(f"wrote {args.table} ({time.perf_counter() - started:.0f} s)", flush=True)


#: How this table differs from the paper's, written below it.
COMPARISON_NOTES = [
    "Where and why these numbers differ from the paper's:",
    "",
    "- **Gradient steps.** The budget above is a small fraction of the paper's 1e6 steps. Supervised methods "
    "(BC(P), MORvS(P)) converge fast, so their Hv at this budget can already be compared with the paper's. The "
    "actor-critic methods (PRMORL's three regularisers, MO-CQL) rest on a vector critic that, after so few TD "
    "steps at gamma 0.995, has not yet learnt preference-dependent values; its Q term pulls the actor to the "
    "same actions at every preference, so their fronts shrink to a small region (see the plots) and their Hv "
    "falls far below the paper's. Regularization Weight Adaptation moves w_bc where that pull hurts (the adapted "
    "w_bc are in each cell's `bc_weights`); compare the fixed and adapted columns.",
    "- **Acting and adaptation settings.** Diffusion samples fewer candidate actions than the paper's 50 and is "
    "evaluated with the fixed w_bc only, and MO-CQL trains fewer steps than the others (both set in the budget "
    "line above, for time).",
    "- **Data.** The first `--n-trajectories` trajectories of a regeneration from the PGMORL policies, not "
    "D4MORL's 50,000, so the behaviour front B is sparser (the B column of the ratio table).",
    "- **Dynamics.** Our envs run Gymnasium's MuJoCo v5 bodies (see the README), not the v2 of mujoco-py; the "
    "regenerated data's behaviour fronts match the paper's B within 2.1% (`benchmarks/results/datasets.md`).",
    "- **Seeds.** The paper averages 3 seeds; a single seed here carries no error bar.",
]


if __name__ == "__main__":
    main()
