"""
Env steps per second of the two rollout backends at evaluation size (101 preferences x 5 episodes).

Both backends run the same seeded episodes with a cheap deterministic policy (a fixed linear map through
tanh, small enough that HalfCheetah does not flip over); the time includes resets and the policy calls,
not env creation (the envs are cached after a warm-up run). The backends take turns run by run, so that a
machine shared with other jobs slows both alike; reports the median of ``--repeats`` runs and the load
average seen.

Usage::

    python benchmarks/rollout_speed.py [--envs 505] [--steps 100] [--repeats 3] [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np
from core import Timer, provenance

from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.rollout import BatchedMOEnv, run_episodes

BACKENDS = ("gymnasium", "mujoco")


def measure(env_id: str, n_envs: int, steps: int, repeats: int, nthread: int) -> list[dict]:
    """Median env steps per second of each backend over ``repeats`` alternating runs of ``n_envs`` episodes."""
    probe = BatchedMOEnv(env_id, 1)
    probe.close()
    weights = np.random.default_rng(0).normal(scale=0.02, size=(probe.obs_dim, probe.act_dim)).astype(np.float32)

    def policy(obs: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return np.tanh(obs @ weights)

    seeds = np.arange(n_envs)
    rates: dict[str, list[float]] = {backend: [] for backend in BACKENDS}
    lengths: dict[str, float] = {}
    for backend in BACKENDS:
        run_episodes(env_id, policy, seeds, max_steps=2, backend=backend, nthread=nthread)  # creates the envs
    for _ in range(repeats):
        for backend in BACKENDS:
            with Timer() as timer:
                batch = run_episodes(env_id, policy, seeds, max_steps=steps, backend=backend, nthread=nthread)
            rates[backend].append(float(batch.lengths.sum() / timer.seconds))
            lengths[backend] = float(batch.lengths.mean())
    return [
        {
            "env_id": env_id,
            "backend": backend,
            "n_envs": n_envs,
            "max_steps": steps,
            "nthread": nthread,
            "mean_length": lengths[backend],
            "steps_per_second_median": float(np.median(rates[backend])),
            "steps_per_second_all": rates[backend],
        }
        for backend in BACKENDS
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", type=int, default=505, help="episodes run together (101 preferences x 5)")
    parser.add_argument("--steps", type=int, default=100, help="steps per episode")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per setting")
    parser.add_argument("--nthread", type=int, default=2, help="threads of the mujoco backend")
    parser.add_argument("--env-ids", nargs="+", default=["MO-HalfCheetah-v2", "MO-Swimmer-v2"])
    parser.add_argument("--out", type=Path, default=None, help="write the results as JSON here")
    args = parser.parse_args()
    results = []
    load_before = os.getloadavg()[0]
    for env_id in args.env_ids:
        for result in measure(env_id, args.envs, args.steps, args.repeats, args.nthread):
            results.append(result)
            print(
                f"{env_id:18s} {result['backend']:9s} {result['steps_per_second_median']:9.0f} env steps/s "
                f"(median of {args.repeats}; {args.envs} envs x {args.steps} steps, mean length "
                f"{result['mean_length']:.0f}, nthread {args.nthread})"
            )
    load = {"before": load_before, "after": os.getloadavg()[0]}
    print(f"1-minute load average {load['before']:.1f} before, {load['after']:.1f} after ({os.cpu_count()} CPUs)")
    if args.out is not None:
        summary = {**provenance(), "load_average": load, "results": results}
        write_text_atomic(args.out, json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
