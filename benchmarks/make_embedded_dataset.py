"""
Regenerate the embedded default dataset ``sb3_prmorl/resources/MO-HalfCheetah-v2_amateur_uniform_embedded.h5``.

It is a small D4MORL-style MO-HalfCheetah-v2 amateur set collected with the PGMORL policies by
:func:`sb3_prmorl.data.collect_d4morl` (PEDA's recipe, seed 0). To stay a few MB inside the package it keeps
whole trajectories of a shorter episode limit (``--max-steps``, default 200 instead of D4MORL's 500; their
last step is a timeout, so bootstrapping goes on there). The provenance is in the file's metadata.

Usage::

    python benchmarks/make_embedded_dataset.py --pgmorl /work/shared/pgmorl/HalfCheetah-v2 \\
        [--n 250] [--max-steps 200] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from sb3_prmorl.data.collect import collect_d4morl
from sb3_prmorl.data.hdf5 import save_dataset
from sb3_prmorl.data.loading import EMBEDDED_DATASET_FILE
from sb3_prmorl.metrics import hypervolume

#: The size the package should not outgrow.
MAX_BYTES = 5 * 1024 * 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--pgmorl", type=Path, required=True, help="the HalfCheetah-v2 PGMORL policy folder")
    parser.add_argument("--n", type=int, default=250, help="trajectories")
    parser.add_argument("--max-steps", type=int, default=200, help="episode limit of the stored trajectories")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--out",
        type=Path,
        default=Path(__file__).resolve().parents[1] / "sb3_prmorl" / "resources" / EMBEDDED_DATASET_FILE,
    )
    args = parser.parse_args()

    dataset = collect_d4morl(
        "MO-HalfCheetah-v2", args.pgmorl, args.n, quality="amateur", seed=args.seed, max_steps=args.max_steps
    )
    dataset.metadata["purpose"] = "embedded default dataset of sb3-prmorl (load_dataset('embedded'))"
    dataset.metadata["command"] = " ".join(["python", "benchmarks/make_embedded_dataset.py", *sys.argv[1:]])
    path = save_dataset(dataset, args.out, compression="gzip", compression_level=9)
    size = os.path.getsize(path)
    front = dataset.behaviour_front()
    print(
        f"wrote {path}: {dataset.n_trajectories} trajectories, {dataset.n_transitions} transitions, "
        f"{size / 1e6:.2f} MB; behaviour front of {len(front)} points, Hv {hypervolume(front, [0.0, 0.0]):.4g}"
    )
    if size > MAX_BYTES:
        raise SystemExit(f"{path} is {size / 1e6:.2f} MB, over the {MAX_BYTES / 1e6:.1f} MB budget: lower --n")


if __name__ == "__main__":
    main()
