"""
Latency of the exported ONNX graph (onnxruntime, CPU) against torch's ``model.predict``, one thread each.

Each policy at SPEC's sizes on the embedded HalfCheetah data (17-D states, 6-D actions; untrained, since acting
costs the same before and after training) acts for one state and for a batch of 505 states (the 101 x 5
evaluation): ``predict`` in float32, ``predict`` in the default precision (bfloat16 autocast where the CPU runs it
fast, else float32 again), and the float32 graph in onnxruntime, on the whole batch in one run and, for the
Diffusion policy, also in runs of the 40 states that ``predict`` scores per network call. The Diffusion graph's
noise is drawn by numpy inside the timed call, as ``predict`` draws its own. The variants take turns call by
call, so that load from other jobs slows them alike; each figure is the median of ``--repeats`` calls (ten times
as many for one state), after one untimed call. The 1-minute load average before and after goes into the JSON:
the figures mean most on an idle machine.

Usage::

    python benchmarks/onnx_latency.py [--repeats 21] [--out benchmarks/results/onnx_latency/onnx_latency.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import onnxruntime
import torch as th
from core import RESULTS, Timer, provenance

from sb3_prmorl import PRMORL, load_dataset
from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.policies import DiffusionPolicy

POLICIES = ("MSEPolicy", "CVAEPolicy", "DiffusionPolicy")
BATCH_SIZES = (1, 505)


def onnx_session(path: Path) -> onnxruntime.InferenceSession:
    """An onnxruntime CPU session on one thread."""
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    return onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def variants(
    model: PRMORL, session: onnxruntime.InferenceSession, inputs: dict[str, np.ndarray]
) -> dict[str, Callable[[], np.ndarray]]:
    """
    The timed calls by name, each acting once for every row of ``inputs``; for the Diffusion policy's batch, also
    the graph run on chunks of the states that ``DiffusionPolicy.act`` scores per network call.
    """
    rng = np.random.default_rng(0)
    policy = model.policy

    def torch_predict(use_bf16: bool | None) -> Callable[[], np.ndarray]:
        def call() -> np.ndarray:
            model.use_bf16 = use_bf16
            return model.predict(inputs["observation"], inputs["preference"], bc_weight=inputs["bc_weight"])[0]

        return call

    def onnx_run(states_per_run: int) -> Callable[[], np.ndarray]:
        def call() -> np.ndarray:
            feeds = dict(inputs)
            if isinstance(policy, DiffusionPolicy):
                shape = (len(feeds["observation"]), policy.n_action_candidates, policy.actor.n_steps, policy.action_dim)
                feeds["noise"] = rng.standard_normal(shape, dtype=np.float32)
            starts = range(0, len(feeds["observation"]), states_per_run)
            runs = [session.run(["action"], {k: v[i : i + states_per_run] for k, v in feeds.items()}) for i in starts]
            return np.concatenate([actions for (actions,) in runs])

        return call

    batch = len(inputs["observation"])
    calls = {
        "torch_float32": torch_predict(False),
        "torch_default": torch_predict(None),
        "onnxruntime": onnx_run(batch),
    }
    if isinstance(policy, DiffusionPolicy) and batch > 1:
        # The states per network call of DiffusionPolicy.act: a graph run of all 505 x 50 candidates leaves cache.
        chunk = policy.candidate_rows_per_call // policy.n_action_candidates
        calls[f"onnxruntime_{chunk}_states_per_run"] = onnx_run(chunk)
    return calls


def measure(policy_name: str, dataset: Any, repeats: int, folder: Path) -> list[dict[str, Any]]:
    """Median latencies of each variant, for each batch size, for one policy."""
    model = PRMORL(policy_name, dataset=dataset, seed=0, device="cpu")
    default_precision = "bfloat16" if model.bf16_enabled else "float32"
    session = onnx_session(model.export_onnx(folder / f"{policy_name}.onnx"))
    rng = np.random.default_rng(1)
    rows = []
    for batch in BATCH_SIZES:
        inputs = {
            "observation": dataset.observations[rng.integers(len(dataset.observations), size=batch)],
            "preference": rng.dirichlet(np.ones(2), size=batch),
            "bc_weight": rng.uniform(0.2, 1.0, size=batch),
        }
        inputs = {name: value.astype(np.float32) for name, value in inputs.items()}
        calls = variants(model, session, inputs)
        outputs = {name: call() for name, call in calls.items()}  # the untimed first calls
        times: dict[str, list[float]] = {name: [] for name in calls}
        for _ in range(repeats * (10 if batch == 1 else 1)):
            for name, call in calls.items():
                with Timer() as timer:
                    call()
                times[name].append(timer.seconds)
        row: dict[str, Any] = {
            "policy": policy_name,
            "batch": batch,
            "calls": len(times["onnxruntime"]),
            "default_precision": default_precision,
            "median_ms": {name: 1e3 * statistics.median(values) for name, values in times.items()},
        }
        if not isinstance(model.policy, DiffusionPolicy):  # the Diffusion graph acts on other noise
            row["max_abs_difference_to_torch_float32"] = float(
                np.abs(outputs["onnxruntime"] - outputs["torch_float32"]).max()
            )
        else:
            row["n_action_candidates"] = model.n_action_candidates
        print(json.dumps(row), flush=True)
        rows.append(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=21, help="timed calls of the 505 batch (x10 for one state)")
    parser.add_argument("--policies", nargs="+", choices=POLICIES, default=list(POLICIES))
    parser.add_argument("--out", type=Path, default=RESULTS / "onnx_latency" / "onnx_latency.json")
    args = parser.parse_args()
    th.set_num_threads(1)
    dataset = load_dataset("embedded")
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as folder:
        results = [row for policy in args.policies for row in measure(policy, dataset, args.repeats, Path(folder))]
    report = {
        **provenance(),
        "onnxruntime": onnxruntime.__version__,
        "threads": {"torch": th.get_num_threads(), "onnxruntime": 1},
        "load_average": {"before": load_before, "after": os.getloadavg()},
        "results": results,
    }
    write_text_atomic(args.out, json.dumps(report, indent=1))
    print(f"load average (1, 5, 15 min) before {load_before}, after {report['load_average']['after']}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
