"""
The MOSB datasets against the paper's ratios to D, from the learning-curve cells alone.

Each MOSB cell folder has its own report and its many variants (``learning_curves.py --report``); this one reads
them together and asks the questions of issue 38 of each dataset: how far beyond its data's front D the best
PRMORL configuration goes, what a user gets from each regulariser's library defaults (no registry variant), and
where the baselines sit, all as ratios to D beside the paper's Table 2 ratios to its own D.

Every entry is a configuration at the largest step that all its seeds reached (the learning-curve table's rule: a
front that fell after its best checkpoint counts as fallen). The best PRMORL row ranks only configurations with at
least :data:`MIN_SEEDS` seeds. "Ahead" means the best PRMORL mean exceeds each baseline's by more than the two seed
standard deviations together, the issue's test::

    python benchmarks/mosb_summary.py        # writes benchmarks/results/mosb_summary/report.md
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from core import DATASETS, METHODS, RESULTS, BenchmarkData, CellStore, Method
from curve_report import DataSummary, curves, final_rows, report_methods

from sb3_prmorl import PRMORL
from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.settings_from_data import choose_policy_settings

#: The folders whose cells are the current MOSB data (``mosb_first_files`` holds data that cannot be made again).
DEFAULT_RESULTS = ("mosb_d4rl_return", "mosb_defaults", "mosb_policy_files")
DEFAULT_OUT = RESULTS / "mosb_summary"
#: The six two-objective MOSB datasets of the paper's Table 2 that the issue names, in its order.
MOSB_DATASETS = (
    "mosb-hopper-medium",
    "mosb-hopper-medium-replay",
    "mosb-walker2d-medium",
    "mosb-walker2d-medium-replay",
    "mosb-halfcheetah-medium",
    "mosb-halfcheetah-medium-replay",
)
#: Issue 38's targets for the best PRMORL front, as a ratio to D (HalfCheetah medium has none).
TARGET_RATIO = {
    "mosb-hopper-medium": 1.2,
    "mosb-hopper-medium-replay": 1.2,
    "mosb-walker2d-medium": 1.4,
    "mosb-walker2d-medium-replay": 1.4,
    "mosb-halfcheetah-medium-replay": 2.2,
}
#: The kinds of data on which a regulariser's library defaults changed before cells recorded the settings chosen
#: from their data: its ``-defaults`` cells on such data without that record ran the older defaults. The Flow
#: policy's single-preference defaults were eta 1 with the critic's lambda until 2026-12-25.
DEFAULTS_CHANGED: dict[str, tuple[str, ...]] = {"flow": ("single-preference",)}
#: The share of the best configuration's Hv that the library's defaults must reach (issue 38).
DEFAULTS_SHARE = 0.9
#: Seeds a configuration needs to be ranked.
MIN_SEEDS = 3
#: The regularisers whose ``<base>-defaults`` method is what a user gets, in column order.
REGULARISERS = (("mse", "MSE"), ("cvae", "CVAE"), ("diffusion", "Diffusion"), ("flow", "Flow"))
BASELINES = (("bcp", "BC(P)"), ("morvs", "MORvS(P)"))
PAPER_REGULARISERS = ("mse", "cvae", "diffusion")


@dataclass(frozen=True)
class Entry:
    """One configuration on one dataset at its largest step that all seeds reached."""

    method: str
    label: str
    step: int
    hv: np.ndarray
    #: the seeds trained on beyond ``step``: their last step and Hv there (``None`` when none were)
    beyond: tuple[int, np.ndarray] | None = None

    @property
    def mean(self) -> float:
        """The mean Hv over seeds."""
        return float(self.hv.mean())

    @property
    def std(self) -> float:
        """The seed standard deviation (0 for one seed)."""
        return float(self.hv.std(ddof=1)) if len(self.hv) > 1 else 0.0

    def ratio(self, front: float) -> str:
        """``mean / D`` with the seeds' spread and count, and the step, for a table (``front``: D in Hv units)."""
        text = f"{self.mean / front:.2f} ± {self.std / front:.2f} (n={len(self.hv)}, {self.step // 1000}k)"
        if self.beyond is not None:
            step, hv = self.beyond
            text += f"; n={len(hv)} on to {step // 1000}k: {hv.mean() / front:.2f}"
        return text


def entries(cells: list[dict[str, Any]], dataset: str, methods: dict[str, Method]) -> dict[str, Entry]:
    """Each method's :class:`Entry` on ``dataset`` (``methods``: :func:`~curve_report.report_methods` of ``cells``)."""
    found = {}
    for (name, method), points in curves(cells).items():
        final = final_rows(points) if name == dataset else None
        if final is not None:
            step, rows = final
            last = max(points)
            beyond = None if last == step else (last, np.array([row[0] for row in points[last]]))
            found[method] = Entry(method, methods[method].label, step, np.array([row[0] for row in rows]), beyond)
    return found


@dataclass
class Source:
    """One dataset's cells, from every folder that has cells on it, and the data summary they share."""

    folders: list[Path]
    summary: DataSummary
    cells: list[dict[str, Any]]


def dataset_sources(folders: Sequence[Path]) -> dict[str, Source]:
    """
    Each MOSB dataset's cells over ``folders``; folders holding cells on different data of one name (two
    generations of files, by their data summaries' fingerprints) are an error.
    """
    sources: dict[str, Source] = {}
    for folder in folders:
        cells = CellStore(folder / "cells").cells()
        for name in sorted({cell["dataset"] for cell in cells} & set(MOSB_DATASETS)):
            summary = DataSummary.read(folder / "data" / f"{name}.json")
            own = [cell for cell in cells if cell["dataset"] == name]
            if name not in sources:
                sources[name] = Source([folder], summary, own)
            elif sources[name].summary.fingerprint != summary.fingerprint:
                raise SystemExit(f"{name}: {sources[name].folders[0]} and {folder} hold cells on different data")
            else:
                twice = {cell["cell"] for cell in own} & {cell["cell"] for cell in sources[name].cells}
                if twice:
                    raise SystemExit(f"cells in more than one folder: {', '.join(sorted(twice))}")
                sources[name].folders.append(folder)
                sources[name].cells.extend(own)
    return sources


def resolved_settings(method: Method, data: BenchmarkData, returns: np.ndarray) -> dict[str, Any]:
    """
    The constructor arguments a PRMORL method trains with on data of these trajectory returns, once the library
    has chosen what it leaves to the data (theta, eta, actor settings:
    :func:`~sb3_prmorl.settings_from_data.choose_policy_settings`).
    """
    kwargs = data.model_kwargs(method)
    policy_kwargs = dict(kwargs.get("policy_kwargs", {}))
    given_actor = dict(policy_kwargs.get("actor_kwargs", {}))
    choice = choose_policy_settings(
        PRMORL.policy_aliases[method.policy],
        returns,
        theta=kwargs.get("theta"),
        bc_scale=kwargs.get("bc_scale"),
        actor_kwargs=given_actor,
        lambda_from=kwargs.get("lambda_from"),
    )
    actor_kwargs = {**given_actor, **choice.actor_kwargs}
    if actor_kwargs:
        policy_kwargs["actor_kwargs"] = actor_kwargs
    resolved = {
        **kwargs,
        "theta": choice.theta,
        "bc_scale": choice.bc_scale,
        "lambda_from": choice.lambda_from,
        "policy_kwargs": policy_kwargs,
    }
    return {"policy": method.policy, **{key: value for key, value in resolved.items() if value != {}}}


def ran_current_defaults(base: str, cells: list[dict[str, Any]], returns: np.ndarray) -> bool:
    """
    Whether ``<base>-defaults`` cells trained with the library's defaults of this checkout: by the settings they
    record as chosen from the data, or, for cells older than that record, unless those defaults have changed
    since on this kind of data (:data:`DEFAULTS_CHANGED`).
    """
    current = choose_policy_settings(PRMORL.policy_aliases[METHODS[f"{base}-defaults"].policy], returns)
    wanted = (current.theta, current.bc_scale, current.lambda_from, current.actor_kwargs)
    for cell in cells:
        record = cell.get("settings_from_data")
        if record is None:
            if current.kind in DEFAULTS_CHANGED.get(base, ()):
                return False
        elif (
            record["theta"],
            record["bc_scale"],
            record.get("lambda_from", "critic"),
            record["actor_kwargs"],
        ) != wanted:
            return False
    return True


def defaults_entry(
    base: str,
    found: dict[str, Entry],
    cells: list[dict[str, Any]],
    methods: dict[str, Method],
    data: BenchmarkData,
    returns: np.ndarray,
) -> tuple[Entry | None, str]:
    """
    What ``PRMORL(<base>'s policy, env, dataset=...)`` gives: the ``<base>-defaults`` cells where they ran this
    checkout's defaults, else those of a registry variant that trains with exactly the same settings on these data
    (its name the second value), else ``None``.
    """
    defaults = f"{base}-defaults"
    own = [cell for cell in cells if cell["method"] == defaults]
    if defaults in found and ran_current_defaults(base, own, returns):
        return found[defaults], ""
    wanted = resolved_settings(METHODS[defaults], data, returns)
    for name, entry in sorted(found.items()):
        method = methods[name]
        if name != defaults and method.is_prmorl and method.base == base:
            if resolved_settings(method, data, returns) == wanted:
                return entry, name
    return None, ""


def best_prmorl(found: dict[str, Entry], methods: dict[str, Method]) -> Entry | None:
    """The PRMORL configuration with the highest mean Hv among those with :data:`MIN_SEEDS` seeds or more."""
    ranked = [e for e in found.values() if methods[e.method].is_prmorl and len(e.hv) >= MIN_SEEDS]
    return max(ranked, key=lambda e: e.mean, default=None)


def is_ahead(best: Entry, baseline: Entry | None) -> str:
    """Whether ``best`` leads ``baseline`` by more than the two seed stds together: yes, no or ``-``."""
    if baseline is None:
        return "-"
    return "yes" if best.mean - baseline.mean > best.std + baseline.std else "no"


def paper_best(paper: dict[str, float]) -> str:
    """The paper's best PRMORL regulariser on a dataset, as a ratio to its D."""
    name = max((m for m in PAPER_REGULARISERS if m in paper), key=lambda m: paper[m], default=None)
    return "-" if name is None else f"{paper[name] / paper['B']:.2f} ({name})"


def summary_lines(folders: Sequence[Path]) -> list[str]:
    """The report's lines."""
    sources = dataset_sources(folders)
    against = [
        "## Against the paper",
        "",
        "| dataset | D ours / paper (1e7) | paper: best PRMORL / D | paper: BC(P), MORvS(P) / D "
        "| ours: best PRMORL / D | its configuration | target / D | ours: BC(P) / D | ours: MORvS(P) / D "
        "| ahead of BC(P), MORvS(P) |",
        "| --- " * 10 + "|",
    ]
    defaults = [
        "## What the library's defaults give",
        "",
        "Each regulariser as `PRMORL(policy, env, dataset=...)` trains it, settings chosen from the data included "
        f"(`sb3_prmorl.settings_from_data`), from its `-defaults` cells or those of a registry variant that "
        "trains with exactly the same settings on those data (named); the last column is the best defaults row "
        f"over the best configuration, which the issue wants at {DEFAULTS_SHARE:g} or more.",
        "",
        "| dataset | " + " | ".join(f"{name} defaults / D" for _, name in REGULARISERS) + " | best defaults / best |",
        "| --- " * (len(REGULARISERS) + 2) + "|",
    ]
    for name in MOSB_DATASETS:
        paper = DATASETS[name].paper_hv
        if name not in sources:
            against.append(f"| {name} | no cells |" + " - |" * 8)
            defaults.append(f"| {name} |" + " - |" * (len(REGULARISERS) + 1))
            continue
        source = sources[name]
        cells, summary = source.cells, source.summary
        front = summary.behaviour_hv
        methods = report_methods(cells)
        found = entries(cells, name, methods)
        best = best_prmorl(found, methods)
        baselines = [found.get(method) for method, _ in BASELINES]
        target = TARGET_RATIO.get(name)
        reached = "-" if target is None or best is None else ("met" if best.mean / front >= target else "missed")
        paper_baselines = ", ".join(f"{paper[m] / paper['B']:.2f}" if m in paper else "-" for m, _ in BASELINES)
        columns = [
            f"{name} ({', '.join(folder.name for folder in source.folders)})",
            f"{front / DATASETS[name].hv_unit:.3g} / {paper.get('B', '-')}",
            paper_best(paper),
            paper_baselines,
            "-" if best is None else best.ratio(front),
            "-" if best is None else best.label,
            f"{target or '-'} ({reached})",
            *("-" if b is None else b.ratio(front) for b in baselines),
            ", ".join("-" if best is None else is_ahead(best, b) for b in baselines),
        ]
        against.append("| " + " | ".join(columns) + " |")
        chosen = [
            defaults_entry(base, found, cells, methods, DATASETS[name], summary.trajectory_returns)
            for base, _ in REGULARISERS
        ]
        rows = [entry for entry, _ in chosen if entry is not None]
        best_default = max(rows, key=lambda e: e.mean, default=None)
        share = "-" if best is None or best_default is None else f"{best_default.mean / best.mean:.2f}"
        texts = [
            "-" if entry is None else entry.ratio(front) + (f" (as `{same}`)" if same else "") for entry, same in chosen
        ]
        defaults.append(f"| {name} | " + " | ".join(texts) + f" | {share} |")
    commits = {cell["code"]["commit"][:8] for source in sources.values() for cell in source.cells}
    return [
        "# MOSB against the paper's ratios to D",
        "",
        "Made by `python benchmarks/mosb_summary.py` from the cells of "
        + ", ".join(f"`{folder.name}/`" for folder in folders)
        + ". Hv as a ratio to the data's own front D (ours: our regenerated files; the paper's: D4RL's), mean ± "
        f"std over seeds, at the largest step all of a configuration's seeds reached; the best PRMORL row ranks "
        f"configurations with {MIN_SEEDS} seeds or more; 'ahead' is a lead larger than the two seed stds together. "
        f"Cells from {len(commits)} commits.",
        "",
        *against,
        "",
        *defaults,
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--results", type=Path, nargs="+", default=[RESULTS / name for name in DEFAULT_RESULTS], help="cell folders"
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out / "report.md", "\n".join(summary_lines(args.results)) + "\n")


if __name__ == "__main__":
    main()
