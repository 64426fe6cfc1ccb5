"""
Where a front is lost: a stored model at each of the 101 preferences, against its data.

A learning-curve cell gives one hypervolume per checkpoint; this script opens it up. It re-runs the cell's last
model (``--models``, the learning-curve cache) at every preference of the grid with the ``w_bc`` its cell adapted
there, recording every episode, and writes per preference:

- the mean vector return, against the data's best scalarised return ``max_tau w . R(tau)`` and whether the data's
  front dominates the model's point (a preference where it does adds nothing to the hypervolume);
- the mean episode length and the falls (episodes ended by a terminal before the time limit);
- the critic's vector value at the first state and action (``PRMORL.predict_values``) against the discounted
  vector return that followed (the model's own gamma), so that a fall the critic did not see shows as an
  over-estimate.

The hypervolume of the re-run is compared with the cell's own: the same reset seeds, but the cells keep ``w_bc`` to
4 digits, and on bodies that fall so small a difference changes some episodes. One JSON per model and checkpoint
(a cell trained on keeps the sweeps of its earlier checkpoints); ``--report`` rebuilds report.md::

    python benchmarks/preference_sweep.py --datasets mosb-hopper-medium --methods flow-defaults --seeds 0 1 2 \\
        --cells benchmarks/results/mosb_policy_files/cells --models benchmarks/cache/learning_curves
    python benchmarks/preference_sweep.py --report
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from core import DATASETS, METHODS, RESULTS, CellStore, EpisodeOpenings, Timer, add_thread_option, provenance

from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.data import MODataset
from sb3_prmorl.metrics import hypervolume, pareto_front
from sb3_prmorl.preferences import evaluation_preferences
from sb3_prmorl.rollout import EVALUATION_STREAM, episode_seeds, run_episodes

DEFAULT_OUT = RESULTS / "preference_sweep"
#: Rows of the report's per-preference tables (every tenth preference of the 101).
REPORT_ROWS = 11


def dominated_by(points: np.ndarray, front: np.ndarray) -> np.ndarray:
    """Whether each point is weakly dominated by some point of ``front`` (no better anywhere, worse somewhere)."""
    at_least = (front[None, :, :] >= points[:, None, :]).all(axis=2)
    better = (front[None, :, :] > points[:, None, :]).any(axis=2)
    return (at_least & better).any(axis=1)


def sweep(model: Any, env_id: str, bc_weights: np.ndarray, n_episodes: int, seed: int) -> dict[str, np.ndarray]:
    """
    Every preference's episodes, recorded: per preference and episode, the vector return, length, fall, the
    critic's value at the first state and the discounted vector return.
    """
    preferences = evaluation_preferences(model.n_objectives).astype(np.float32)
    n = len(preferences)
    rows = np.repeat(preferences, n_episodes, axis=0)
    weights = np.repeat(np.asarray(bc_weights, dtype=np.float32), n_episodes)
    seeds = episode_seeds(seed, n, n_episodes, EVALUATION_STREAM).reshape(-1)
    batch = run_episodes(
        env_id, lambda obs, idx: model.predict_batch(obs, rows[idx], weights[idx]), seeds.tolist(), record=True
    )
    openings = EpisodeOpenings.of(batch.trajectories, model.gamma)
    shape = (n, n_episodes)
    return {
        "preferences": preferences,
        "bc_weights": np.asarray(bc_weights, dtype=np.float64),
        "returns": batch.returns.reshape(*shape, -1),
        "lengths": np.asarray(batch.lengths).reshape(shape),
        "falls": openings.falls.reshape(shape),
        "start_values": model.predict_values(openings.starts, openings.first_actions, rows, weights).reshape(
            *shape, -1
        ),
        "discounted_returns": openings.discounted_returns.reshape(*shape, -1),
    }


def summarise(result: dict[str, np.ndarray], data_returns: np.ndarray) -> dict[str, Any]:
    """The sweep per preference against the data, as JSON-able lists, and its hypervolume."""
    mean_returns = result["returns"].mean(axis=1)
    origin = np.zeros(mean_returns.shape[1])  # the protocol's reference point
    data_front = pareto_front(data_returns)
    best_data = (result["preferences"].astype(np.float64) @ data_returns.T).max(axis=1)
    return {
        "hypervolume": float(hypervolume(mean_returns, origin)),
        "data_hypervolume": float(hypervolume(data_front, origin)),
        "preferences": result["preferences"].round(4).tolist(),
        "bc_weights": result["bc_weights"].round(4).tolist(),
        "mean_returns": mean_returns.round(2).tolist(),
        "utility": (result["preferences"] * mean_returns).sum(axis=1).round(2).tolist(),
        "data_best_utility": best_data.round(2).tolist(),
        "dominated_by_data": dominated_by(mean_returns, data_front).tolist(),
        "mean_lengths": result["lengths"].mean(axis=1).round(1).tolist(),
        "falls": result["falls"].sum(axis=1).tolist(),
        "start_values": result["start_values"].mean(axis=1).round(2).tolist(),
        "discounted_returns": result["discounted_returns"].mean(axis=1).round(2).tolist(),
    }


def run_model(args: argparse.Namespace, data_name: str, dataset: MODataset, method: str, seed: int) -> None:
    name = f"{data_name}_{method}_s{seed}"
    cell = CellStore(args.cells).load(name)
    if cell is None:
        raise SystemExit(f"{name}: no learning-curve cell in {args.cells}")
    checkpoint = cell["checkpoints"][-1]
    # One sweep per checkpoint: a cell that trains on keeps the sweeps of its earlier models.
    store, swept = CellStore(args.out / "cells"), f"{name}_step{checkpoint['step']}"
    if store.load(swept) is not None:
        print(f"{swept}: done", flush=True)
        return
    if "adapted" not in checkpoint:
        raise SystemExit(f"{name}: its last checkpoint has no adapted w_bc (a PRMORL cell with adaptation is needed)")
    if cell["data_fingerprint"] != dataset.fingerprint():
        raise SystemExit(f"{name}: its cell was made on other data than {data_name} in {args.cache_data}")
    path = args.models / f"{name}.zip"
    if not path.is_file():
        raise SystemExit(f"{name}: no model file {path}")
    model = METHODS[method].model_class.load(path, device="cpu")
    if int(model.num_timesteps) != checkpoint["step"]:
        raise SystemExit(f"{path} is at step {model.num_timesteps}, its cell's last checkpoint at {checkpoint['step']}")
    with Timer() as timer:
        result = sweep(
            model,
            DATASETS[data_name].env_id,
            np.asarray(checkpoint["adapted"]["bc_weights"]),
            checkpoint["protocol"]["n_episodes"],
            checkpoint["protocol"]["seed"],
        )
    summary = summarise(result, dataset.trajectory_returns())
    store.save(
        swept,
        {
            "cell": swept,
            "dataset": data_name,
            "method": method,
            "seed": seed,
            "step": checkpoint["step"],
            "data_fingerprint": dataset.fingerprint(),
            "cell_hypervolume": checkpoint["adapted"]["hypervolume"],
            "seconds": timer.seconds,
            **summary,
            **provenance(),
        },
    )
    print(f"{swept}: Hv {summary['hypervolume']:.4g} (cell {checkpoint['adapted']['hypervolume']:.4g})", flush=True)


# --- report ------------------------------------------------------------------------------------------------


def report(out: Path) -> str:
    """Per dataset, method and step, the sweep at every tenth preference over seeds, and a summary line."""
    cells = CellStore(out / "cells").cells()
    lines = [
        "# Where the front is lost: 101 preferences against the data",
        "",
        "Made by `python benchmarks/preference_sweep.py --report` from the cells here. Each model is a learning-curve",
        "model at its last checkpoint, run at the 101 preferences with the w_bc its cell adapted, 5 episodes each.",
        "Columns, means over seeds: the return at w; w . R against the data's best max_tau w . R(tau); how many",
        "seeds' points the data's front dominates; the episode length and the falls (summed over seeds and",
        "episodes); the critic's w . Q at the first state against the discounted w . R that followed.",
    ]
    for data_name, method, step in sorted({(cell["dataset"], cell["method"], cell["step"]) for cell in cells}):
        runs = [cell for cell in cells if (cell["dataset"], cell["method"], cell["step"]) == (data_name, method, step)]
        prefs = np.asarray(runs[0]["preferences"])
        stacked = {key: np.asarray([cell[key] for cell in runs], dtype=np.float64) for key in _PER_PREFERENCE}
        hv = [cell["hypervolume"] for cell in runs]
        lost = stacked["dominated_by_data"].mean(axis=0)
        falls = stacked["falls"].sum(axis=(0, 1))
        episodes = len(runs) * len(prefs) * 5
        lines += [
            "",
            f"## {data_name}, {method}, step {step}",
            "",
            f"Seeds {[cell['seed'] for cell in runs]}: Hv {np.mean(hv):.3e} "
            f"({np.mean(hv) / runs[0]['data_hypervolume']:.2f} D, D = {runs[0]['data_hypervolume']:.3e}; "
            f"the cells' own {np.mean([c['cell_hypervolume'] for c in runs]):.3e}). The data's front dominates "
            f"{lost.mean():.0%} of the points; {int(falls)} of {episodes} episodes fell.",
            "",
            "| w | w_bc | return | w . R | data's best w . R | dominated | length | falls | w . Q(s_0) | "
            "discounted w . R |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for i in np.linspace(0, len(prefs) - 1, REPORT_ROWS).round().astype(int):
            w = prefs[i]
            value = stacked["start_values"][:, i] @ w
            discounted = stacked["discounted_returns"][:, i] @ w
            returns = stacked["mean_returns"][:, i].mean(axis=0)
            lines.append(
                f"| {_vector(w, 2)} | {stacked['bc_weights'][:, i].mean():.2f} | {_vector(returns, 0)} | "
                f"{stacked['utility'][:, i].mean():,.0f} | {stacked['data_best_utility'][0, i]:,.0f} | "
                f"{int(stacked['dominated_by_data'][:, i].sum())}/{len(runs)} | "
                f"{stacked['mean_lengths'][:, i].mean():.0f} | {int(stacked['falls'][:, i].sum())} | "
                f"{value.mean():,.0f} | {discounted.mean():,.0f} |"
            )
    return "\n".join(lines) + "\n"


_PER_PREFERENCE = (
    "bc_weights",
    "mean_returns",
    "utility",
    "data_best_utility",
    "dominated_by_data",
    "mean_lengths",
    "falls",
    "start_values",
    "discounted_returns",
)


def _vector(values: np.ndarray, digits: int) -> str:
    return "(" + ", ".join(f"{value:,.{digits}f}" for value in values) + ")"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--datasets", nargs="+", default=["mosb-hopper-medium"], choices=sorted(DATASETS))
    prmorl = [name for name, method in METHODS.items() if method.is_prmorl]
    parser.add_argument("--methods", nargs="+", default=["flow-defaults"], choices=prmorl)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    cells = RESULTS / "mosb_policy_files" / "cells"
    parser.add_argument("--cells", type=Path, default=cells, help="learning-curve cells")
    parser.add_argument("--models", type=Path, default=Path("benchmarks/cache/learning_curves"), help="their models")
    parser.add_argument("--cache-data", type=Path, default=Path("benchmarks/cache"), help="dataset cache")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--report", action="store_true", help="only rebuild report.md")
    add_thread_option(parser)
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    if not args.report:
        for data_name in args.datasets:
            dataset = DATASETS[data_name].load(args.cache_data)
            for method in args.methods:
                for seed in args.seeds:
                    run_model(args, data_name, dataset, method, seed)
    write_text_atomic(args.out / "report.md", report(args.out))
    print(f"wrote {args.out / 'report.md'}")


if __name__ == "__main__":
    main()
