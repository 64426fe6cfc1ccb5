"""Peak memory of training PRMORL on a 1M-transition HalfCheetah-sized dataset, loaded from our HDF5 file.

A first process writes a synthetic dataset (2,000 trajectories x 500 steps, obs 17, act 6, 2 objectives) to a
temporary HDF5 file; a second, fresh process loads it, builds the model and trains a few gradient steps, and
reports its peak resident memory (``ru_maxrss``), so nothing of the writer's memory is counted.

    python benchmarks/memory.py                 # MSEPolicy
    python benchmarks/memory.py --policy DiffusionPolicy --steps 20
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

from core import RESULTS, provenance

from sb3_prmorl._io import write_text_atomic


def write_dataset(path: Path, n_trajectories: int, length: int) -> None:
    """A synthetic HalfCheetah-sized dataset in the project's HDF5 format."""
    import numpy as np

    from sb3_prmorl import MODataset, save_dataset

    rng = np.random.default_rng(0)
    n = n_trajectories * length
    observations = rng.normal(size=(n, 17)).astype(np.float32)
    dataset = MODataset(
        observations=observations,
        actions=rng.uniform(-1, 1, size=(n, 6)).astype(np.float32),
        rewards=rng.uniform(0, 1, size=(n, 2)).astype(np.float32),
        next_observations=np.roll(observations, -1, axis=0),
        terminals=np.zeros(n, dtype=bool),
        timeouts=np.tile(np.arange(length) == length - 1, n_trajectories),
        trajectory_lengths=np.full(n_trajectories, length),
        env_id="MO-HalfCheetah-v2",
    )
    save_dataset(dataset, path, compression=None)


def train_and_measure(path: Path, policy: str, steps: int) -> dict[str, float]:
    """Load, build, train; return the peak resident memory in MB."""
    from sb3_prmorl import PRMORL, load_dataset

    dataset = load_dataset(path)
    model = PRMORL(policy, dataset=dataset, seed=0, device="cpu")
    model.learn(steps)
    return {
        "transitions": model.replay_buffer.size,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="MSEPolicy")
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--trajectories", type=int, default=2000)
    parser.add_argument("--length", type=int, default=500)
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(train_and_measure(args.child, args.policy, args.steps)))
        return

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "million.h5"
        write_dataset(path, args.trajectories, args.length)
        child = [sys.executable, __file__, "--child", str(path), "--policy", args.policy, "--steps", str(args.steps)]
        output = subprocess.run(child, check=True, capture_output=True, text=True).stdout
    result = {
        **provenance(),
        "policy": args.policy,
        **json.loads(output.strip().splitlines()[-1]),
    }
    print(json.dumps(result))
    write_text_atomic(RESULTS / "memory" / f"memory_{args.policy}.json", json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
