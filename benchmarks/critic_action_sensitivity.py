"""
How much the critic's values depend on the action, against how large they are, as a PRMORL model trains.

The actor's Q term is normalised by ``lambda = 1 / mean |w . Q|`` (TD3+BC), so what pulls the actor away from the
data is the action-dependent part of ``w . Q`` divided by its whole size. This trains one benchmark method on one
benchmark dataset and, at each checkpoint, on fixed data states: the training lambda (over buffer batches, at the
training preferences), and per preference and ``w_bc`` the actor's mean ``|a|^2``, its squared distance to the data's
actions, and the critic's mean vector value (the ensemble's mean) of four actions: the data's, the actor's, zero and
the data's signs (the corners of the action box). On single-preference data with an action-cost objective (MOSB's
energy, ``5 - |a|^2``) the immediate energy of zero and corner actions differs by ``action_dim``, which bounds
from below what the critic should see between them.

Usage::

    python benchmarks/critic_action_sensitivity.py --dataset mosb-halfcheetah-medium --method mse-eta0.1 --seed 0 \\
        --checkpoints 2500 5000 10000 --out benchmarks/results/critic_action_sensitivity
    python benchmarks/critic_action_sensitivity.py --report  # report.md there: mean +- std over seeds
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from core import (
    DATASETS,
    METHODS,
    RESULTS,
    Timer,
    add_thread_option,
    format_value,
    model_kwargs,
    provenance,
    require_clean_tree,
    utc_now,
)

from sb3_prmorl._io import write_text_atomic

PREFERENCES = ((0.0, 1.0), (0.5, 0.5), (1.0, 0.0))


@th.no_grad()
def probe(model: Any, observations: np.ndarray, actions: np.ndarray, bc_weights: list[float]) -> list[dict]:
    """The actor's actions and the critic's values of four actions, per preference and ``w_bc``."""
    policy = model.policy
    states = policy.normalize_observation(th.as_tensor(observations, dtype=th.float32))
    data_actions = th.as_tensor(actions, dtype=th.float32)
    rows = []
    for preference in PREFERENCES:
        preferences = th.tensor(preference, dtype=th.float32).expand(len(states), -1)
        for bc_weight in bc_weights:
            conditions = model._conditions(states, preferences, th.full((len(states), 1), bc_weight))
            actor_actions = policy.act(conditions, preferences)
            probes = {
                "data": data_actions,
                "actor": actor_actions,
                "zero": th.zeros_like(data_actions),
                "corners": data_actions.sign(),
            }
            values = {
                name: policy.critic(policy.critic_input(conditions, a)).float().mean(dim=(0, 1)).tolist()
                for name, a in probes.items()
            }
            rows.append(
                {
                    "preference": list(preference),
                    "bc_weight": bc_weight,
                    "actor_sq_norm": float((actor_actions**2).sum(dim=1).mean()),
                    "actor_sq_distance_to_data": float(((actor_actions - data_actions) ** 2).sum(dim=1).mean()),
                    "q": values,
                }
            )
    return rows


@th.no_grad()
def training_lambda(model: Any, n_batches: int = 8) -> float:
    """The mean of the actor update's own ``lambda = 1 / mean |w . Q(s, pi)|`` over buffer batches."""
    scales = []
    for _ in range(n_batches):
        batch = model.replay_buffer.sample(model.batch_size)
        conditions = model._conditions(batch.observations, batch.preferences, batch.bc_weights)
        scales.append(float(model._actor_loss(batch, conditions)[2]))
    return float(np.mean(scales))


def report(out: Path) -> str:
    """Per dataset, method, step, preference and ``w_bc``: mean +- std over the seeds' runs in ``out``."""
    groups: dict[tuple, list[tuple[dict, dict]]] = {}
    for path in sorted(out.glob("*.json")):
        run = json.loads(path.read_text())
        for checkpoint in run["checkpoints"]:
            for row in checkpoint["rows"]:
                key = (run["dataset"], run["method"], checkpoint["step"], tuple(row["preference"]), row["bc_weight"])
                groups.setdefault(key, []).append((checkpoint, row))
    lines = [
        "# Critic action sensitivity",
        "",
        "Made by `python benchmarks/critic_action_sensitivity.py --report` from the runs here (one JSON per run).",
        "Mean ± std over seeds (n). lambda: the actor update's 1 / mean |w . Q| at the training preferences;",
        "Q zero - corners: the critic's value of zero actions minus that of the data's signs, per objective;",
        "|a|^2: the actor's mean squared action; |a - a_data|^2: its mean squared distance to the data's actions.",
        "",
        "| dataset | method | step | w | w_bc | n | lambda | Q zero - corners | actor \\|a\\|^2 "
        "| actor \\|a - a_data\\|^2 |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for (dataset, method, step, preference, bc_weight), items in sorted(groups.items()):
        lambdas = [checkpoint["lambda"] for checkpoint, _ in items]
        gaps = np.array([np.subtract(row["q"]["zero"], row["q"]["corners"]) for _, row in items])
        gap = ", ".join(format_value(gaps[:, k].tolist(), digits=2) for k in range(gaps.shape[1]))
        norms = [row["actor_sq_norm"] for _, row in items]
        distances = [row["actor_sq_distance_to_data"] for _, row in items]
        lines.append(
            f"| {dataset} | {method} | {step} | {list(preference)} | {bc_weight} | {len(items)} | "
            f"{format_value(lambdas, digits=3)} | [{gap}] | {format_value(norms, digits=3)} | "
            f"{format_value(distances, digits=3)} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--dataset", choices=sorted(DATASETS))
    parser.add_argument("--method", choices=sorted(METHODS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--checkpoints", type=int, nargs="+", default=[2500, 5000, 10000])
    parser.add_argument("--bc-weights", type=float, nargs="+", default=[0.2, 0.5, 1.0])
    parser.add_argument("--states", type=int, default=2048, help="data states probed (fixed by --seed)")
    parser.add_argument("--diffusion-candidates", type=int, default=10, help="actions the Diffusion policy samples")
    parser.add_argument("--cache-data", type=Path, default=Path("benchmarks/cache"), help="dataset cache")
    parser.add_argument("--out", type=Path, default=RESULTS / "critic_action_sensitivity")
    parser.add_argument("--allow-dirty", action="store_true", help="run from a tree with uncommitted sb3_prmorl/")
    parser.add_argument("--report", action="store_true", help="write <out>/report.md from the runs there")
    add_thread_option(parser)
    args = parser.parse_args()
    if args.report:
        write_text_atomic(args.out / "report.md", report(args.out))
        print(args.out / "report.md")
        return
    if args.dataset is None or args.method is None:
        parser.error("--dataset and --method are required unless --report")
    require_clean_tree(args.allow_dirty)
    th.set_num_threads(args.threads)

    data, method = DATASETS[args.dataset], METHODS[args.method]
    dataset = data.load(args.cache_data)
    kwargs = model_kwargs(args.method, data, args.diffusion_candidates)
    model = method.model_class(method.policy, dataset=dataset, seed=args.seed, device="cpu", **kwargs)
    index = np.random.default_rng(args.seed).choice(dataset.n_transitions, args.states, replace=False)
    result: dict[str, Any] = {
        "dataset": args.dataset, "method": args.method, "seed": args.seed, "model_kwargs": kwargs,
        "data_fingerprint": dataset.fingerprint(), **provenance(), "checkpoints": [],
    }  # fmt: skip
    path = args.out / f"{args.dataset}_{args.method}_s{args.seed}.json"
    timer = Timer()
    for step in sorted(args.checkpoints):
        with timer:
            model.learn(step - model.num_timesteps, reset_num_timesteps=False)
        rows = probe(model, dataset.observations[index], dataset.actions[index], args.bc_weights)
        checkpoint = {"step": step, "train_seconds": timer.seconds, "lambda": training_lambda(model), "rows": rows}
        result["checkpoints"].append({**checkpoint, "finished_utc": utc_now()})
        args.out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, json.dumps(result, indent=1))
        print(f"step {step}: lambda {checkpoint['lambda']:.4g}")
        for row in rows:
            q = "  ".join(f"{name} {np.round(value, 1).tolist()}" for name, value in row["q"].items())
            print(f"  w {row['preference']} w_bc {row['bc_weight']}: |a|^2 {row['actor_sq_norm']:.2f}  {q}")
    print(path)


if __name__ == "__main__":
    main()
