"""Draw the README's figure: PRMORL's and BC(P)'s fronts on MOSB HalfCheetah medium, over the data's returns.

It reads the stored benchmark cells (no training) and writes ``docs/_static/mosb_halfcheetah_medium_front.png``::

    python docs/scripts/front_figure.py --cells benchmarks/results/mosb_d4rl_return

The cells' folder is an argument because the benchmark results may move; the figure is committed, so the docs
build does not need the cells.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from sb3_prmorl.metrics import pareto_front
from sb3_prmorl.plotting import save_figure

METHODS = {"diffusion-eta1": "PRMORL (Diffusion, eta 1)", "bcp": "BC(P)"}


def checkpoint(path: Path, step: int) -> dict:
    cell = json.loads(path.read_text())
    return next(entry for entry in cell["checkpoints"] if entry["step"] == step)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=Path, default=Path("benchmarks/results/mosb_d4rl_return"))
    parser.add_argument("--dataset", default="mosb-halfcheetah-medium")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--step", type=int, default=10_000)
    parser.add_argument("--out", type=Path, default=Path("docs/_static/mosb_halfcheetah_medium_front.png"))
    args = parser.parse_args()

    from matplotlib.figure import Figure

    data = json.loads((args.cells / "data" / f"{args.dataset}.json").read_text())
    returns = np.asarray(data["trajectory_returns"])
    figure = Figure(figsize=(6.4, 4.2))
    ax = figure.add_subplot()
    ax.scatter(returns[:, 0], returns[:, 1], s=6, color="0.75", label="data: trajectory returns")
    behaviour = pareto_front(returns)
    ax.plot(behaviour[:, 0], behaviour[:, 1], color="0.4", lw=1.5, label="data's front B")
    for method, label in METHODS.items():
        entry = checkpoint(args.cells / "cells" / f"{args.dataset}_{method}_s{args.seed}.json", args.step)
        result = entry.get("adapted") or entry["front"]  # a baseline has no w_bc to adapt
        front = pareto_front(np.asarray(result["mean_returns"]))
        ax.plot(front[:, 0], front[:, 1], marker="o", ms=3, lw=1, label=label)
    ax.set_xlabel("objective 1: running speed (vx + 1, summed)")
    ax.set_ylabel("objective 2: energy saved (5 - |a|², summed)")
    ax.set_title(f"MOSB HalfCheetah medium: one SAC agent's data, fronts at {args.step:,} steps (seed {args.seed})")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    figure.tight_layout()
    save_figure(figure, args.out)
    print(args.out)


if __name__ == "__main__":
    main()
