"""
Learners at the data's own preference: PRMORL beside d3rlpy's TD3+BC on single-preference (MOSB) data.

On data from one behaviour policy, the most direct test of a learner is at that policy's own trade-off ``w``, the
mean of ``R / |R|_1`` over the data's trajectories (``R`` a trajectory's vector return). Each learner trains on the
file's transitions and acts at ``w`` for ``--episodes`` episodes at each checkpoint. A cell records, per episode,
the scalarised return ``w . R``, the length, whether it fell (ended by a terminal before the time limit), the
discounted return from its first state and the learner's own value estimate there, so that a falling curve shows
whether the critic saw it coming.

- PRMORL methods (names of the benchmark registry, e.g. ``mse-defaults``, ``mse-paper``) train as PRMORL always
  does, on the vector rewards; at each checkpoint ``w_bc`` is adapted at ``w`` (Algorithm 2, seed 0), and the value
  is ``w . Q(s_0, pi(s_0))`` of the pessimistic critic (``PRMORL.predict_values``).
- ``d3rlpy-td3bc`` is d3rlpy's ``TD3PlusBC`` as its D4RL reproduction script sets it (standardised observations,
  alpha 2.5, actor every 2 steps, batch 256), trained on the rewards scalarised at ``w``; its value is
  ``predict_value(s_0, pi(s_0))``.

A cell is written after each checkpoint and its model kept in ``--cache``; the same command resumes there.
d3rlpy pins gymnasium 1.0.0, so it gets a venv of its own (this library runs on gymnasium 1.0 as well)::

    python -m venv /tmp/d3rlpy-venv && /tmp/d3rlpy-venv/bin/pip install torch==2.13.0
    /tmp/d3rlpy-venv/bin/pip install -e ".[d3rlpy-comparison]"
    /tmp/d3rlpy-venv/bin/python benchmarks/own_preference.py --datasets mosb-hopper-medium mosb-walker2d-medium \\
        --learners mse-defaults d3rlpy-td3bc --seeds 0 1 2 --checkpoints 5000 10000 20000
    python benchmarks/own_preference.py --report     # report.md from the cells
"""

from __future__ import annotations

import argparse
import math
import statistics
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from core import (
    DATASETS,
    METHODS,
    RESULTS,
    CellStore,
    EpisodeOpenings,
    Timer,
    add_thread_option,
    provenance,
    require_clean_tree,
)

from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.data import MODataset
from sb3_prmorl.rollout import run_episodes

D3RLPY = "d3rlpy-td3bc"
DEFAULT_OUT = RESULTS / "own_preference"
GAMMA = 0.99


def own_preference(dataset: MODataset) -> np.ndarray:
    """The data's own trade-off: the mean approximate behaviour preference ``R / |R|_1`` of its trajectories."""
    return dataset.estimated_preferences().mean(axis=0)


def trajectory_ends(dataset: MODataset) -> np.ndarray:
    """The index of each trajectory's last transition."""
    return dataset.trajectory_starts + np.asarray(dataset.trajectory_lengths) - 1


def data_summary(dataset: MODataset, preference: np.ndarray) -> dict[str, Any]:
    """``w . R`` of the data's trajectories (mean, std, count) and the share of them that fell."""
    utilities = dataset.trajectory_returns() @ preference
    ends = trajectory_ends(dataset)
    return {
        "preference": preference.round(4).tolist(),
        "utility_mean": float(utilities.mean()),
        "utility_std": float(utilities.std()),
        "n_trajectories": int(dataset.n_trajectories),
        "fall_share": float(np.asarray(dataset.terminals)[ends].mean()),
        "fingerprint": dataset.fingerprint(),
    }


# --- learners ----------------------------------------------------------------------------------------------


class PRMORLLearner:
    """A PRMORL method of the registry, acting at ``w`` with the ``w_bc`` adapted there."""

    suffix = ".zip"

    def __init__(self, method: str, data_name: str, dataset: MODataset, seed: int, model_path: Path) -> None:
        method_spec = METHODS[method]
        self.env_id = DATASETS[data_name].env_id
        if model_path.is_file():
            self.model = method_spec.model_class.load(model_path, dataset=dataset, device="cpu")
        else:
            kwargs = DATASETS[data_name].model_kwargs(method_spec)
            self.model = method_spec.model_class(method_spec.policy, dataset=dataset, seed=seed, device="cpu", **kwargs)
        self.bc_weight = 1.0

    @property
    def steps(self) -> int:
        return int(self.model.num_timesteps)

    def train_to(self, step: int) -> None:
        self.model.learn(step - self.model.num_timesteps, reset_num_timesteps=False)

    def prepare(self, preference: np.ndarray) -> None:
        """Algorithm 2 at ``w`` alone, after the models of earlier checkpoints' weights are dropped."""
        self.bc_weight = float(self.model.adapt_weight(self.env_id, preference[None], replace=True, seed=0)[0])

    def act(self, observations: np.ndarray, preference: np.ndarray) -> np.ndarray:
        rows = np.repeat(preference[None].astype(np.float32), len(observations), axis=0)
        return self.model.predict_batch(observations, rows, np.full(len(observations), self.bc_weight, np.float32))

    def value(self, observations: np.ndarray, actions: np.ndarray, preference: np.ndarray) -> np.ndarray:
        rows = np.repeat(preference[None].astype(np.float32), len(observations), axis=0)
        weights = np.full(len(observations), self.bc_weight, np.float32)
        return self.model.predict_values(observations, actions, rows, weights) @ preference

    def save(self, path: Path) -> None:
        self.model.save(path)


class D3rlpyLearner:
    """d3rlpy's TD3PlusBC on the rewards scalarised at ``w``, as d3rlpy's D4RL reproduction sets it."""

    suffix = ".pt"

    def __init__(
        self, dataset: MODataset, preference: np.ndarray, seed: int, model_path: Path, start_step: int
    ) -> None:
        try:
            import d3rlpy
        except ImportError as error:
            raise SystemExit(
                "d3rlpy-td3bc needs d3rlpy, which pins gymnasium 1.0.0: install it in a venv of its own, "
                "pip install -e '.[d3rlpy-comparison]' (see this script's docstring)"
            ) from error
        self.d3rlpy = d3rlpy
        ends = np.zeros(len(dataset.actions), dtype=bool)
        ends[trajectory_ends(dataset)] = True
        terminals = np.asarray(dataset.terminals, dtype=bool)
        # d3rlpy cuts episodes at terminals and timeouts: every trajectory end that is not a fall is a timeout.
        self.transitions = d3rlpy.dataset.MDPDataset(
            observations=np.asarray(dataset.observations, dtype=np.float32),
            actions=np.asarray(dataset.actions, dtype=np.float32),
            rewards=(np.asarray(dataset.rewards) @ preference).astype(np.float32),
            terminals=terminals.astype(np.float32),
            timeouts=(ends & ~terminals).astype(np.float32),
        )
        d3rlpy.seed(seed)
        self.algo = d3rlpy.algos.TD3PlusBCConfig(
            actor_learning_rate=3e-4,
            critic_learning_rate=3e-4,
            batch_size=256,
            target_smoothing_sigma=0.2,
            target_smoothing_clip=0.5,
            alpha=2.5,
            update_actor_interval=2,
            observation_scaler=d3rlpy.preprocessing.StandardObservationScaler(),
        ).create(device="cpu:0")
        self.n_steps = start_step
        if start_step:
            # save_model/load_model hold the networks and optimisers as torch tensors (torch.load's safe default);
            # d3rlpy's load_learnable would unpickle the whole object. The scaler is fitted on the same data again.
            from d3rlpy.algos.utility import build_scalers_with_transition_picker

            build_scalers_with_transition_picker(self.algo, self.transitions)
            self.algo.build_with_dataset(self.transitions)
            self.algo.load_model(str(model_path))

    @property
    def steps(self) -> int:
        return self.n_steps

    def train_to(self, step: int) -> None:
        n = step - self.n_steps
        self.algo.fit(
            self.transitions,
            n_steps=n,
            n_steps_per_epoch=n,
            show_progress=False,
            save_interval=10**9,
            logger_adapter=self.d3rlpy.logging.NoopAdapterFactory(),
        )
        self.n_steps = step

    def prepare(self, preference: np.ndarray) -> None:
        pass

    def act(self, observations: np.ndarray, preference: np.ndarray) -> np.ndarray:
        return self.algo.predict(np.asarray(observations, dtype=np.float32))

    def value(self, observations: np.ndarray, actions: np.ndarray, preference: np.ndarray) -> np.ndarray:
        return self.algo.predict_value(np.asarray(observations, dtype=np.float32), np.asarray(actions, np.float32))

    def save(self, path: Path) -> None:
        self.algo.save_model(str(path))


def evaluate(learner: Any, env_id: str, preference: np.ndarray, n_episodes: int) -> dict[str, Any]:
    """``n_episodes`` episodes at ``w`` (reset seeds 0, 1, ...): returns, lengths, falls, start values."""
    learner.prepare(preference)
    batch = run_episodes(env_id, lambda obs, idx: learner.act(obs, preference), np.arange(n_episodes), record=True)
    openings = EpisodeOpenings.of(batch.trajectories, GAMMA)
    values = learner.value(openings.starts, openings.first_actions, preference)
    return {
        "utilities": (batch.returns @ preference).round(2).tolist(),
        "lengths": np.asarray(batch.lengths).tolist(),
        "falls": openings.falls.tolist(),
        "discounted_utilities": (openings.discounted_returns @ preference).round(2).tolist(),
        "start_values": np.asarray(values).round(2).tolist(),
        "bc_weight": getattr(learner, "bc_weight", None),
    }


def run_cell(args: argparse.Namespace, data_name: str, dataset: MODataset, learner_name: str, seed: int) -> None:
    store = CellStore(args.out / "cells")
    name = f"{data_name}_{learner_name}_s{seed}"
    preference = own_preference(dataset)
    cell = store.load(name) or {
        "cell": name,
        "dataset": data_name,
        "learner": learner_name,
        "seed": seed,
        "data": data_summary(dataset, preference),
        **provenance(),
        "checkpoints": [],
    }
    done = {row["step"] for row in cell["checkpoints"]}
    todo = [step for step in sorted(args.checkpoints) if step not in done]
    if not todo:
        print(f"{name}: done", flush=True)
        return
    args.cache.mkdir(parents=True, exist_ok=True)
    suffix = D3rlpyLearner.suffix if learner_name == D3RLPY else PRMORLLearner.suffix

    def model_path(step: int) -> Path:
        # One file per checkpoint, the older one removed only after the cell records the newer: a run cut at any
        # point resumes from the model of the cell's last checkpoint.
        return args.cache / f"{name}_step{step}{suffix}"

    start = max(done, default=0)
    if start and not model_path(start).is_file():
        raise SystemExit(f"{name}'s cell ends at step {start}, but {model_path(start)} is missing")
    if learner_name == D3RLPY:
        learner: Any = D3rlpyLearner(dataset, preference, seed, model_path(start), start)
    else:
        learner = PRMORLLearner(learner_name, data_name, dataset, seed, model_path(start))
    for step in todo:
        with Timer() as training:
            learner.train_to(step)
        learner.save(model_path(step))
        with Timer() as evaluation:
            row = evaluate(learner, DATASETS[data_name].env_id, preference, args.episodes)
        cell["checkpoints"].append(
            {"step": step, "train_seconds": training.seconds, "eval_seconds": evaluation.seconds, **row}
        )
        store.save(name, cell)
        model_path(start).unlink(missing_ok=True)
        start = step
        print(f"{name} @ {step}: w.R {np.mean(row['utilities']):.0f}, falls {sum(row['falls'])}", flush=True)


# --- report ------------------------------------------------------------------------------------------------


def _mean_std(values: list[float]) -> str:
    if not values:
        return "-"
    if len(values) == 1:
        return f"{values[0]:,.0f}"
    return f"{statistics.mean(values):,.0f} ± {statistics.stdev(values):,.0f}"


def report(out: Path) -> str:
    """The tables of the cells in ``out/cells``: per dataset, learner and step, over seeds."""
    cells = CellStore(out / "cells").cells()
    lines = [
        "# Learners at the data's own preference",
        "",
        "Made by `python benchmarks/own_preference.py --report` from the cells here. Each learner acts at the data's",
        "own trade-off w (the mean of R / |R|_1 over its trajectories). Per checkpoint: the mean over seeds of each",
        "seed's mean w . R over its episodes (± the std over seeds), its ratio to the data's mean w . R, the falls",
        "(episodes that ended by a terminal, summed over seeds), and the learner's value at the first state against",
        f"the discounted (gamma {GAMMA}) w . R that followed, both averaged over every episode.",
    ]
    for data_name in sorted({cell["dataset"] for cell in cells}):
        of_data = [cell for cell in cells if cell["dataset"] == data_name]
        data = of_data[0]["data"]
        lines += [
            "",
            f"## {data_name}",
            "",
            f"w = {data['preference']}; the data's w . R: {data['utility_mean']:,.0f} ± {data['utility_std']:,.0f} "
            f"over {data['n_trajectories']} trajectories, {data['fall_share']:.0%} of which fell.",
            "",
            "| learner | step | seeds | w . R | / data | falls | value at s_0 | discounted w . R |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for learner in sorted({cell["learner"] for cell in of_data}):
            runs = [cell for cell in of_data if cell["learner"] == learner]
            for step in sorted({row["step"] for cell in runs for row in cell["checkpoints"]}):
                rows = [row for cell in runs for row in cell["checkpoints"] if row["step"] == step]
                means = [float(np.mean(row["utilities"])) for row in rows]
                falls = sum(sum(row["falls"]) for row in rows)
                episodes = sum(len(row["falls"]) for row in rows)
                values = [v for row in rows for v in row["start_values"]]
                discounted = [v for row in rows for v in row["discounted_utilities"]]
                ratio = statistics.mean(means) / data["utility_mean"] if means else math.nan
                lines.append(
                    f"| {learner} | {step} | {len(rows)} | {_mean_std(means)} | {ratio:.2f} | {falls}/{episodes} | "
                    f"{np.mean(values):,.0f} | {np.mean(discounted):,.0f} |"
                )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    mosb = [name for name, data in DATASETS.items() if data.is_mosb]
    parser.add_argument("--datasets", nargs="+", default=["mosb-hopper-medium", "mosb-walker2d-medium"], choices=mosb)
    learners = [name for name, method in METHODS.items() if method.is_prmorl] + [D3RLPY]
    parser.add_argument("--learners", nargs="+", default=["mse-defaults", D3RLPY], choices=learners)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--checkpoints", nargs="+", type=int, default=[5000, 10000, 20000])
    parser.add_argument("--episodes", type=int, default=5, help="episodes at w per checkpoint")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--cache", type=Path, default=Path("benchmarks/cache/own_preference"))
    parser.add_argument("--cache-data", type=Path, default=Path("benchmarks/cache"))
    parser.add_argument("--allow-dirty", action="store_true", help="run on a library tree with uncommitted changes")
    parser.add_argument("--report", action="store_true", help="only rebuild report.md")
    add_thread_option(parser)
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    if not args.report:
        require_clean_tree(args.allow_dirty)
        for data_name in args.datasets:
            dataset = DATASETS[data_name].load(args.cache_data)
            for learner in args.learners:
                for seed in args.seeds:
                    run_cell(args, data_name, dataset, learner, seed)
    write_text_atomic(args.out / "report.md", report(args.out))
    print(f"wrote {args.out / 'report.md'}")


if __name__ == "__main__":
    main()
