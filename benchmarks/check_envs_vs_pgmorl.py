"""
Check the rebuilt D4MORL envs against PGMORL's own objective vectors.

Rolls every PGMORL policy of a folder deterministically (one 500-step episode each, reset seed = policy
index, all in one batched rollout) in ``MO-HalfCheetah-v2`` / ``MO-Swimmer-v2`` / ``MO-Ant-v2`` and compares
the returns with ``objs.txt``. Run with and without MuJoCo's solver warm start, to show that disabling it (the
default of the envs the batched ``mujoco.rollout`` backend steps, which it then reproduces exactly) leaves the
fidelity unchanged; each result records whether it is the env's default. An env whose folder is missing is
listed as skipped.

Usage::

    python benchmarks/check_envs_vs_pgmorl.py --pgmorl /work/shared/pgmorl \
        [--out benchmarks/results/reference_checks/check_envs_vs_pgmorl.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from core import Timer, provenance

from sb3_prmorl.data.pgmorl import load_pgmorl_policies
from sb3_prmorl.envs import make_env
from sb3_prmorl.rollout import run_episodes

ENVS = {"HalfCheetah-v2": "MO-HalfCheetah-v2", "Swimmer-v2": "MO-Swimmer-v2", "Ant-v2": "MO-Ant-v2"}


def check(folder: Path, env_id: str, solver_warmstart: bool) -> dict:
    """Returns of every policy of ``folder`` in ``env_id`` against ``objs.txt``."""
    policies = load_pgmorl_policies(folder)
    n = policies.n_policies
    index = np.arange(n)

    def policy(obs: np.ndarray, rows: np.ndarray) -> np.ndarray:
        return policies.act(obs, index[rows])

    with Timer() as timer:
        batch = run_episodes(env_id, policy, index, env_kwargs={"solver_warmstart": solver_warmstart})
    seconds = timer.seconds
    env = make_env(env_id)
    default_warmstart = env.unwrapped.solver_warmstart
    env.close()
    target = policies.objectives
    # Relative error of each objective, per policy; and of the mean objective vector over all policies.
    relative = np.abs(batch.returns - target) / np.maximum(np.abs(target), 1e-8)
    return {
        "env_id": env_id,
        "solver_warmstart": solver_warmstart,
        "env_default": solver_warmstart == default_warmstart,
        "n_policies": n,
        "seconds": seconds,
        "terminated_early": int(np.sum(batch.lengths < 500)),
        "mean_return": batch.returns.mean(axis=0).tolist(),
        "mean_objs_txt": target.mean(axis=0).tolist(),
        "mean_vector_relative_error": (
            np.abs(batch.returns.mean(axis=0) - target.mean(axis=0)) / np.abs(target.mean(axis=0))
        ).tolist(),
        "per_policy_relative_error_median": np.median(relative, axis=0).tolist(),
        "per_policy_relative_error_mean": relative.mean(axis=0).tolist(),
        "per_policy_relative_error_max": relative.max(axis=0).tolist(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pgmorl", type=Path, required=True, help="folder holding HalfCheetah-v2/, Swimmer-v2/, ...")
    parser.add_argument("--out", type=Path, default=None, help="write the results as JSON here")
    args = parser.parse_args()
    results: list[dict] = []
    for folder_name, env_id in ENVS.items():
        if not (args.pgmorl / folder_name / "objs.txt").exists():
            print(f"{env_id:18s} skipped: no PGMORL policies in {args.pgmorl / folder_name}")
            results.append({"env_id": env_id, "skipped": f"no PGMORL policies in {folder_name}/"})
            continue
        for warmstart in (False, True):
            result = check(args.pgmorl / folder_name, env_id, warmstart)
            results.append(result)
            print(
                f"{env_id:18s} warmstart={str(warmstart):5s}{' (default)' if result['env_default'] else ''} "
                f"policies={result['n_policies']} "
                f"mean return {np.round(result['mean_return'], 1)} vs objs.txt {np.round(result['mean_objs_txt'], 1)}: "
                f"mean-vector error {np.round(100 * np.array(result['mean_vector_relative_error']), 2)} %, "
                f"median per-policy error {np.round(100 * np.array(result['per_policy_relative_error_median']), 2)} % "
                f"(max {np.round(100 * np.array(result['per_policy_relative_error_max']), 2)} %) "
                f"({result['seconds']:.1f} s, {result['terminated_early']} ended early)"
            )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({**provenance(), "results": results}, indent=2))


if __name__ == "__main__":
    main()
