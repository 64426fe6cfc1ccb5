"""
Regenerate the datasets embedded in the package (``sb3_prmorl/resources/``, see
:data:`sb3_prmorl.data.loading.EMBEDDED_DATASETS`).

``d4morl-halfcheetah-amateur`` is a small D4MORL-style MO-HalfCheetah-v2 amateur set collected with the PGMORL
policies by :func:`sb3_prmorl.data.collect_d4morl` (PEDA's recipe, seed 0). To stay a few MB inside the package
it keeps whole trajectories of a shorter episode limit (``--max-steps``, default 200 instead of D4MORL's 500;
their last step is a timeout, so bootstrapping goes on there).

``mosb-halfcheetah-medium`` is the first ``--n-steps`` (20,000: 20 episodes) of MOSB HalfCheetah medium data,
rolled out from the committed SAC behaviour policy (``benchmarks/behaviour_policies/``) by
:func:`sb3_prmorl.data.mosb.rollout_mosb` with ``--seed``. The provenance of each is in the file's metadata.

Usage::

    python benchmarks/make_embedded_dataset.py d4morl-halfcheetah-amateur --pgmorl /work/shared/pgmorl/HalfCheetah-v2 \\
        [--n 250] [--max-steps 200] [--seed 0]
    python benchmarks/make_embedded_dataset.py mosb-halfcheetah-medium [--n-steps 20000] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from sb3_prmorl.data.collect import collect_d4morl
from sb3_prmorl.data.dataset import MODataset
from sb3_prmorl.data.hdf5 import save_dataset
from sb3_prmorl.data.loading import EMBEDDED_DATASETS, load_dataset
from sb3_prmorl.data.mosb import rollout_mosb
from sb3_prmorl.metrics import hypervolume

#: The committed behaviour policy the MOSB sample is rolled out from.
MOSB_POLICY = Path(__file__).resolve().parent / "behaviour_policies" / "MOSB-HalfCheetah-v5_medium_policy.pt"

#: The size the package should not outgrow.
MAX_BYTES = 5 * 1024 * 1024


def main() -> None:
    parser = argparse.ArgumentParser(description="Regenerate a dataset embedded in the package.")
    parser.add_argument("name", choices=sorted(EMBEDDED_DATASETS))
    parser.add_argument("--pgmorl", type=Path, help="the HalfCheetah-v2 PGMORL policy folder (D4MORL set)")
    parser.add_argument("--n", type=int, default=250, help="trajectories (D4MORL set)")
    parser.add_argument("--max-steps", type=int, default=200, help="episode limit of the stored trajectories (D4MORL)")
    parser.add_argument("--policy", type=Path, default=MOSB_POLICY, help="the SAC behaviour policy (MOSB set)")
    parser.add_argument("--n-steps", type=int, default=20_000, help="transitions (MOSB set)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, help="the file to write (default: the package's resource)")
    args = parser.parse_args()
    out = args.out or Path(__file__).resolve().parents[1] / "sb3_prmorl" / "resources" / EMBEDDED_DATASETS[args.name]

    if args.name == "mosb-halfcheetah-medium":
        dataset = _mosb_sample(args.policy, args.n_steps, args.seed)
    else:
        if args.pgmorl is None:
            parser.error(f"{args.name} needs --pgmorl, the PGMORL policy folder")
        dataset = collect_d4morl(
            "MO-HalfCheetah-v2", args.pgmorl, args.n, quality="amateur", seed=args.seed, max_steps=args.max_steps
        )
    dataset.metadata["purpose"] = f"dataset embedded in sb3-prmorl (load_dataset('embedded:{args.name}'))"
    dataset.metadata["command"] = " ".join(["python", "benchmarks/make_embedded_dataset.py", *sys.argv[1:]])
    path = save_dataset(dataset, out, compression="gzip", compression_level=9)
    size = os.path.getsize(path)
    front = dataset.behaviour_front()
    print(
        f"wrote {path}: {dataset.n_trajectories} trajectories, {dataset.n_transitions} transitions, "
        f"{size / 1e6:.2f} MB; behaviour front of {len(front)} points, Hv {hypervolume(front, [0.0, 0.0]):.4g}"
    )
    if size > MAX_BYTES:
        raise SystemExit(f"{path} is {size / 1e6:.2f} MB, over the {MAX_BYTES / 1e6:.1f} MB budget: lower --n")


def _mosb_sample(policy: Path, n_steps: int, seed: int) -> MODataset:
    """The first ``n_steps`` MOSB medium transitions the behaviour policy rolls out with ``seed``, in our schema."""
    with tempfile.TemporaryDirectory() as folder:
        rolled = rollout_mosb(policy, Path(folder) / "medium.hdf5", n_steps=n_steps, seed=seed)
        dataset = load_dataset(rolled)
    dataset.metadata.pop("source_file", None)  # a temporary path, meaningless in the package
    return dataset


if __name__ == "__main__":
    main()
