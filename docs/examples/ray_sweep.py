"""A sweep of PRMORL settings as Ray tasks: one task per (policy, eta, seed) cell, on the embedded dataset.

Each task trains one model, adapts ``w_bc`` and evaluates its front, and returns the metrics; the driver prints a
table. Run it on this machine (``--address local`` starts a Ray for the run) or on a cluster::

    python docs/examples/ray_sweep.py --address local --steps 200 --episodes 1 --divisions 10
    python docs/examples/ray_sweep.py --address HEAD_IP:6379 --steps 6000     # a cluster (see the sweeps page)

The installed ``sb3_prmorl`` (the ``ray`` extra) must be the same version on every node; the embedded dataset ships
inside it, so no node needs a data file.
"""

from __future__ import annotations

import argparse
import itertools

import ray


@ray.remote(num_cpus=1, max_retries=3)
def run_cell(policy: str, bc_scale: float, seed: int, steps: int, args: argparse.Namespace) -> dict:
    """Train, adapt and evaluate one model; the metrics of its front."""
    import torch

    from sb3_prmorl import PRMORL, evaluate_pareto_front, load_dataset
    from sb3_prmorl.preferences import evaluation_preferences

    torch.set_num_threads(1)  # the task reserved one CPU
    dataset = load_dataset("embedded")
    model = PRMORL(policy, dataset=dataset, bc_scale=bc_scale, seed=seed)
    model.learn(steps)
    preferences = evaluation_preferences(dataset.n_objectives, args.divisions)  # None: the paper's grid
    model.adapt_weight(preference=preferences, max_steps=args.max_steps)
    front = evaluate_pareto_front(model, preferences=preferences, n_episodes=args.episodes, max_steps=args.max_steps)
    return {"policy": policy, "eta": bc_scale, "seed": seed, "hv": front.hypervolume, "eu": front.expected_utility}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--address", default="local", help="'local', 'auto' or HEAD_IP:6379")
    parser.add_argument("--policies", nargs="+", default=["MSEPolicy"])
    parser.add_argument("--bc-scales", nargs="+", type=float, default=[10.0, 50.0])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--steps", type=int, default=6000, help="gradient steps per cell")
    parser.add_argument("--episodes", type=int, default=5, help="evaluation episodes per preference")
    parser.add_argument("--divisions", type=int, default=None, help="preference grid (default: 101 preferences)")
    parser.add_argument("--max-steps", type=int, default=200, help="episode length (the embedded data's)")
    args = parser.parse_args()

    ray.init(address=None if args.address == "local" else args.address)
    cells = itertools.product(args.policies, args.bc_scales, args.seeds)
    futures = [run_cell.remote(*cell, args.steps, args) for cell in cells]
    print(f"{'policy':<12} {'eta':>6} {'seed':>4} {'Hv':>12} {'EU':>9}")
    for result in ray.get(futures):
        print(
            f"{result['policy']:<12} {result['eta']:>6g} {result['seed']:>4} {result['hv']:>12.4g} {result['eu']:>9.1f}"
        )
    ray.shutdown()


if __name__ == "__main__":
    main()
