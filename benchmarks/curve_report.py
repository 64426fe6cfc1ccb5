"""
The learning-curve report, from the cells alone: the summary markdown (each metric per checkpoint, EU inside and
outside the data's range and any preference gaps, fronts against B, and the methods across datasets with bootstrap
intervals), the D4MORL- or MOSB-style table (each cell at the largest budget all its seeds reached) and the plots
(Hv against gradient steps and against training wall-clock, each front beside the data's returns).

``benchmarks/learning_curves.py --report`` runs it; the cells are the ones ``learning_curves.py`` writes. What the
report needs of each dataset (its front B, its range of behaviour preferences, its gaps and trajectory returns) is
kept beside the cells as ``<out>/data/<name>.json`` (:class:`DataSummary`), so that the report is rebuilt on a
machine without the data, such as one where a MOSB file cannot be made again bit for bit.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from core import DATASETS, METHODS, RESULTS, CellStore, Method, format_value, grid_subset, provenance

from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.acting_range import beyond_data_range
from sb3_prmorl.cli import behaviour_row
from sb3_prmorl.data import MODataset, in_preference_gaps
from sb3_prmorl.envs import objective_names
from sb3_prmorl.intervals import aggregate_interval, probability_of_improvement
from sb3_prmorl.metrics import expected_utility_max, hypervolume

#: The D4MORL cells (and their preference-gap variants); other experiments pass their own ``--out``.
DEFAULT_OUT = RESULTS / "d4morl"


def load_named_dataset(name: str, args: argparse.Namespace) -> MODataset:
    """A registry dataset, read from the ``--cache-data`` folder."""
    return DATASETS[name].load(args.cache_data, args.pgmorl, args.n_trajectories)


@dataclass(frozen=True)
class DataSummary:
    """
    What the report uses of one dataset, small enough to commit beside the cells.

    :param name: the registry name
    :param fingerprint: :meth:`~sb3_prmorl.data.MODataset.fingerprint` of the data
    :param behaviour_hv: B, the Hv of the data's trajectory returns against the dataset's reference point
    :param behaviour_range: per-objective ``[low, high]`` of the behaviour preferences (:func:`behaviour_range`)
    :param preference_gaps: the ``preference_gaps`` record of a gap variant's metadata (empty for whole data)
    :param behaviour_front: B's points
    :param trajectory_returns: every trajectory's returns, for the front plots
    """

    name: str
    fingerprint: str
    behaviour_hv: float
    behaviour_range: list[list[float]]
    preference_gaps: list[dict[str, Any]]
    behaviour_front: np.ndarray
    trajectory_returns: np.ndarray

    @property
    def n_objectives(self) -> int:
        """The number of objectives."""
        return self.trajectory_returns.shape[1]

    @classmethod
    def of(cls, name: str, dataset: MODataset) -> DataSummary:
        """The summary of a registry dataset, read from its data."""
        return cls(
            name=name,
            fingerprint=dataset.fingerprint(),
            behaviour_hv=behaviour_row(dataset, DATASETS[name].reference(dataset.n_objectives))[1],
            behaviour_range=behaviour_range(dataset),
            preference_gaps=dataset.metadata.get("preference_gaps", []),
            behaviour_front=dataset.behaviour_front(),
            trajectory_returns=dataset.trajectory_returns(),
        )

    def write(self, path: Path) -> None:
        """Write the summary as JSON (floats in full: the report made from it equals the one made from the data)."""
        record = {key: getattr(self, key) for key in self.__dataclass_fields__}
        record = {key: value.tolist() if isinstance(value, np.ndarray) else value for key, value in record.items()}
        write_text_atomic(path, json.dumps({**provenance(), **record}, indent=1) + "\n")

    @classmethod
    def read(cls, path: Path) -> DataSummary:
        """Read a summary written by :meth:`write` (its provenance stamp aside)."""
        record = json.loads(path.read_text(encoding="utf-8"))
        record = {key: record[key] for key in cls.__dataclass_fields__}
        for key in ("behaviour_front", "trajectory_returns"):
            record[key] = np.asarray(record[key], dtype=np.float64)
        return cls(**record)


def data_summaries(
    names: Sequence[str], cells: list[dict[str, Any]], args: argparse.Namespace
) -> dict[str, DataSummary]:
    """
    Each dataset's :class:`DataSummary`: the one stored in ``<out>/data/`` where it is the cells' data's (the data
    are then not read at all: a MOSB medium file would be rolled out anew, minutes per file), else from the data
    where they are here and are the cells' own (the summary is then written).

    :raises SystemExit: where a dataset is neither here nor summarised, or neither is the data the cells ran on
    """
    summaries = {}
    for name in names:
        path = args.out / "data" / f"{name}.json"
        stored = DataSummary.read(path) if path.is_file() else None
        recorded = {cell.get("data_fingerprint") for cell in cells if cell["dataset"] == name} - {None}
        if stored is not None and (not recorded or stored.fingerprint in recorded):
            summaries[name] = stored
            continue
        try:
            summary = DataSummary.of(name, load_named_dataset(name, args))
        except (SystemExit, OSError, ValueError) as error:
            if stored is None:
                raise SystemExit(f"{name}: no data here ({error}) and no summary in {path}") from error
            summary = stored
        if recorded and summary.fingerprint not in recorded:
            if stored is None or stored.fingerprint not in recorded:
                raise SystemExit(
                    f"{name}: the data here (fingerprint {summary.fingerprint[:8]}) are not those its cells ran on "
                    f"({', '.join(sorted(f[:8] for f in recorded))}), and {path} does not hold those either"
                )
            summary = stored
        elif summary is not stored:
            summary.write(path)
        summaries[name] = summary
    return summaries


def checkpoint_preferences(point: dict[str, Any], n_objectives: int) -> np.ndarray:
    """The evaluation preferences of a stored checkpoint, rebuilt from its protocol record."""
    protocol = point["protocol"]
    return grid_subset(n_objectives, protocol["n_preferences"], protocol.get("divisions"))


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
    """Write ``<out>/report.md``, the plots and the table (``<out>/table.md`` unless ``--table``) from the cells."""
    cells = CellStore(args.out / "cells").cells()
    datasets = sorted({cell["dataset"] for cell in cells})
    methods = report_methods(cells)
    loaded = data_summaries(datasets, cells, args)
    behaviour = {name: summary.behaviour_hv for name, summary in loaded.items()}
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
                lambda preferences, gaps=loaded[name].preference_gaps: in_preference_gaps(
                    preferences, {"preference_gaps": gaps}
                ),
                "inside and outside the preference gaps",
            )
        # Preferences beyond the data's own range of behaviour preferences are extrapolation for every method.
        data_range = loaded[name].behaviour_range
        lines += utility_split_lines(
            name,
            cells,
            in_behaviour_range(data_range),
            "inside and outside the data's range of behaviour preferences "
            f"(w_1 in [{data_range[0][0]:.2f}, {data_range[1][0]:.2f}])",
        )
        reference = data.reference(loaded[name].n_objectives)
        lines += coverage_lines(name, cells, loaded[name].behaviour_front, behaviour[name], reference)
        lines += training_log_lines(name, cells, methods)
    lines += interval_lines(cells, behaviour)
    write_text_atomic(args.out / "report.md", "\n".join(lines) + "\n")
    write_d4morl_table(cells, behaviour, args)
    plot(cells, behaviour, args)
    plot_fronts(cells, loaded, args)


#: The training-log values that the report shows, in its column order.
TRAINING_LOG_COLUMNS = ("q_mean", "critic_loss", "lambda", "bc_loss")


def training_log_lines(name: str, cells: list[dict[str, Any]], methods: dict[str, Method]) -> list[str]:
    """
    The cells' training logs (``learning_curves.TrainingLog``) on one dataset: the mean over seeds (± std) of each
    logged value in the 1,000 steps before the first log row and before each checkpoint, per method.
    """
    logged: dict[str, list[dict[str, Any]]] = {}
    for cell in cells:
        if cell["dataset"] == name and cell.get("train_log"):
            logged.setdefault(cell["method"], []).append(cell)
    if not logged:
        return []
    lines = [
        "### Training log",
        "",
        "Means over the 1,000 gradient steps before each step shown (q_mean: the critics' mean value of the data's "
        "actions, over members and objectives; lambda: the actor's Q-term scale, 1 / mean |w . Q|).",
        "",
        "| method | step | seeds | " + " | ".join(TRAINING_LOG_COLUMNS) + " |",
        "| --- | --- | --- | " + " | ".join("---" for _ in TRAINING_LOG_COLUMNS) + " |",
    ]
    for method, method_cells in sorted(logged.items()):
        steps = {row["step"] for cell in method_cells for row in cell["train_log"]}
        shown = sorted(({min(steps)} | {p["step"] for c in method_cells for p in c["checkpoints"]}) & steps)
        for step in shown:
            rows = [row for cell in method_cells for row in cell["train_log"] if row["step"] == step]
            values = [format_value([row[key] for row in rows if key in row]) for key in TRAINING_LOG_COLUMNS]
            lines.append(f"| {methods[method].label} | {step} | {len(rows)} | " + " | ".join(values) + " |")
    return [*lines, ""]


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
    label = METHODS[reference].label
    lines = [
        "## Across datasets, with 95% stratified bootstrap intervals",
        "",
        f"Hv / B (B: each dataset's own front) and the probability of improvement over {label} "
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
            f"| method | steps | Hv / B IQM | Hv / B mean | P(Hv > {label}) | P(EU > {label}) |",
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
    """Where the table goes: the one given, else beside the cells (so a report of other cells never overwrites
    another experiment's table)."""
    return out / "table.md" if table is None else table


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


def plot_fronts(cells: list[dict[str, Any]], datasets: dict[str, DataSummary], args: argparse.Namespace) -> None:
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
                    dataset.trajectory_returns,
                    path=args.out / "plots" / f"{name}_{method}_front.png",
                    title=f"{name}: {methods[method].label} (seed {cell['seed']}, step {point['step']})",
                )
                plt.close(figure)
            continue
        if dataset.n_objectives != 2 or not chosen:
            continue
        # The same labels that plot_pareto_front falls back to, so that the figure's own labels match its panels'.
        names = list(objective_names(DATASETS[name].env_id) or ()) or ["objective 1", "objective 2"]
        # One panel per method on shared axes: overlaid, seven fronts of 101 points hide each other and the data.
        columns = min(4, len(chosen))
        rows = -(-len(chosen) // columns)
        figure, axes = plt.subplots(
            rows,
            columns,
            figsize=(3.4 * columns, 3.0 * rows + 0.5),
            sharex=True,
            sharey=True,
            squeeze=False,
            layout="constrained",
        )
        behaviour_front = dataset.behaviour_front[np.argsort(dataset.behaviour_front[:, 0])]
        for index, (axis, (method, cell)) in enumerate(zip(axes.flat, chosen.items(), strict=False)):
            point = cell["checkpoints"][-1]
            axis.plot(*behaviour_front.T, color="black", linewidth=0.8, label="the data's front (B)")
            plot_pareto_front(
                np.asarray(point[main_variant(cell)]["mean_returns"]),
                checkpoint_preferences(point, 2),
                dataset.trajectory_returns,
                ax=axis,
                title=f"{methods[method].label}\n(seed {cell['seed']}, step {point['step']})",
                objective_names=names,
                colorbar=False,
            )
            axis.title.set_fontsize(8)
            axis.label_outer()
            if index + columns >= len(chosen):
                # The lowest panel of its column keeps the x axis's labels, also above an empty slot of the last row.
                axis.tick_params(labelbottom=True)
                axis.set_xlabel(names[0])
            if index:
                axis.get_legend().remove()
        for axis in axes.flat[len(chosen) :]:
            axis.set_visible(False)
        scale = plt.cm.ScalarMappable(plt.Normalize(0.0, 1.0), "viridis")
        figure.colorbar(scale, ax=axes, label=f"preference for {names[0]}", shrink=0.8)
        figure.suptitle(f"{name}: each method's front over the data")
        figure.savefig(args.out / "plots" / f"{name}_fronts.png", dpi=100)
        plt.close(figure)
