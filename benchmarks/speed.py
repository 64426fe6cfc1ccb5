"""Update speed of each PRMORL policy (and of the MO-CQL baseline, on request) beside this machine's FLOP floor.

For each policy and problem size: gradient steps per second at batch 256 (one critic step per gradient step, an
actor step every ``policy_delay`` steps, the policy's default: 1 for MSE, Diffusion and Flow, 2 for CVAE), the FLOPs of
an average step (``torch.utils.flop_counter``), the matrix multiply rate measured in the same run, and the efficiency
``floor time / measured time``.

The policies' repeats are interleaved (one repeat of each in turn), so a change in the machine's load while the run
goes on touches every policy alike and the ratios between them stay fair. ``--flow-steps`` times the Flow policy at
each of several Euler step counts, ``--flow-residual`` with its residual actor beside the one-step one.

``--profile`` adds where a step's time goes (``torch.profiler``): the share in matrix multiplies, the kernels
launched per step, and their fixed cost (the per-call time of a one-element op, measured in the same run). That
fixed cost times the kernel count bounds what batching several models into one computation could save: batching
shares the launches, not the arithmetic.

    python benchmarks/speed.py                       # both sizes, all policies, writes benchmarks/results/speed/
    python benchmarks/speed.py --sizes halfcheetah --policies MSEPolicy --repeats 3 --steps 100
    python benchmarks/speed.py --sizes halfcheetah --profile --output benchmarks/results/speed/speed_profile.json
    python benchmarks/speed.py --sizes halfcheetah --policies MOCQL --bf16 --steps 20 --output /tmp/mocql.json
    python benchmarks/speed.py --sizes halfcheetah --compile --output /tmp/speed_compiled.json
    python benchmarks/speed.py --sizes halfcheetah --policies DiffusionPolicy FlowPolicy --flow-steps 10 5
    python benchmarks/speed.py --sizes halfcheetah --policies MSEPolicy FlowPolicy --flow-residual
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from core import RESULTS, Timer, provenance
from torch.utils.flop_counter import FlopCounterMode

from sb3_prmorl import PRMORL, MODataset
from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.baselines import MOCQL

SIZES = {"hopper": (11, 3), "halfcheetah": (17, 6)}
POLICIES = ("MSEPolicy", "CVAEPolicy", "DiffusionPolicy", "FlowPolicy")
#: Timed only when named: a step costs about 30 PRMORL critic steps.
BASELINES = ("MOCQL",)


def synthetic_dataset(obs_dim: int, act_dim: int, n_transitions: int = 20_000, seed: int = 0) -> MODataset:
    """Random transitions of the given sizes in 500-step trajectories (speed does not depend on the values)."""
    rng = np.random.default_rng(seed)
    return MODataset(
        observations=rng.normal(size=(n_transitions, obs_dim)),
        actions=rng.uniform(-1, 1, size=(n_transitions, act_dim)),
        rewards=rng.uniform(0, 1, size=(n_transitions, 2)),
        next_observations=rng.normal(size=(n_transitions, obs_dim)),
        terminals=np.zeros(n_transitions, dtype=bool),
        timeouts=np.zeros(n_transitions, dtype=bool),
        trajectory_lengths=np.full(n_transitions // 500, 500),
    )


def matmul_rate(m: int = 256, k: int = 400, n: int = 400, seconds: float = 1.0) -> float:
    """fp32 GFLOP/s of an ``(m x k) @ (k x n)`` product, the typical layer of the update."""
    a, b = th.randn(m, k), th.randn(k, n)
    for _ in range(20):
        a @ b
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(50):
            a @ b
        count += 50
    return 2 * m * k * n * count / (time.perf_counter() - start) / 1e9


def build_model(policy: str, dataset: MODataset, batch_size: int, bf16: bool, **kwargs: Any) -> PRMORL | MOCQL:
    """A PRMORL model with ``policy`` (and ``kwargs``), or the MO-CQL baseline for ``"MOCQL"``."""
    kwargs = {"dataset": dataset, "batch_size": batch_size, "seed": 0, "device": "cpu", "use_bf16": bf16, **kwargs}
    return MOCQL(**kwargs) if policy == "MOCQL" else PRMORL(policy, **kwargs)


def step_flops(model: PRMORL | MOCQL, n_steps: int = 2) -> float:
    """FLOPs of one gradient step, averaged over ``n_steps`` (a multiple of policy_delay covers the actor step)."""
    with FlopCounterMode(display=False) as counter:
        model.train(gradient_steps=n_steps, batch_size=model.batch_size)
    return counter.get_total_flops() / n_steps


def interleaved_rates(models: Sequence[PRMORL | MOCQL], n_steps: int, repeats: int) -> list[tuple[list[float], float]]:
    """
    Measured gradient steps per second of each model's ``train``, one value per repeat, after a 20-step warm-up;
    repeat ``i`` of every model runs before repeat ``i + 1`` of any.

    :return: per model, the rates and the warm-up's seconds (with ``compile_update``, mostly compilation)
    """
    warm_ups = []
    for model in models:
        with Timer() as warm_up:
            model.train(gradient_steps=20, batch_size=model.batch_size)
        warm_ups.append(warm_up.seconds)
    rates: list[list[float]] = [[] for _ in models]
    for _ in range(repeats):
        for model, model_rates in zip(models, rates, strict=True):
            with Timer() as timer:
                model.train(gradient_steps=n_steps, batch_size=model.batch_size)
            model_rates.append(n_steps / timer.seconds)
    return list(zip(rates, warm_ups, strict=True))


MATMUL_OPS = ("aten::mm", "aten::addmm", "aten::bmm", "aten::baddbmm")


def launch_cost_us(calls: int = 20_000) -> float:
    """Microseconds per call of a one-element in-place add: the fixed cost of a kernel launch from Python."""
    x = th.zeros(1)
    with Timer() as timer:
        for _ in range(calls):
            x.add_(1.0)
    return timer.seconds / calls * 1e6


def step_profile(model: PRMORL | MOCQL, n_steps: int = 20) -> dict[str, float]:
    """The matrix-multiply share of a step's operator time and the kernels launched per step."""
    with th.profiler.profile(activities=[th.profiler.ProfilerActivity.CPU]) as profiler:
        model.train(gradient_steps=n_steps, batch_size=model.batch_size)
    events = profiler.key_averages()
    total = sum(event.self_cpu_time_total for event in events)
    matmul = sum(event.self_cpu_time_total for event in events if event.key in MATMUL_OPS)
    kernels = sum(event.count for event in events if event.key.startswith("aten::"))
    return {"matmul_share": round(matmul / total, 3), "aten_calls_per_step": round(kernels / n_steps)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", nargs="+", default=list(SIZES), choices=list(SIZES))
    parser.add_argument("--policies", nargs="+", default=list(POLICIES), choices=[*POLICIES, *BASELINES])
    parser.add_argument("--steps", type=int, default=100, help="gradient steps per timed repeat")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--bf16", action="store_true", help="train under bfloat16 autocast (use_bf16=True)")
    parser.add_argument("--compile", action="store_true", help="compile the update (compile_update=True)")
    parser.add_argument("--threads", type=int, help="torch threads (default: torch's, 2 here)")
    parser.add_argument(
        "--flow-steps", type=int, nargs="+", help="Flow policy's Euler steps, a row for each (default: the library's)"
    )
    parser.add_argument(
        "--flow-residual", action="store_true", help="also time the Flow policy with its residual actor"
    )
    parser.add_argument("--profile", action="store_true", help="also record where a step's time goes")
    parser.add_argument("--output", type=Path, default=RESULTS / "speed" / "speed.json")
    args = parser.parse_args()
    if args.compile and "MOCQL" in args.policies:
        parser.error("--compile applies to the PRMORL policies, not to MOCQL")
    if args.threads:
        th.set_num_threads(args.threads)

    rate = matmul_rate()
    launch_us = launch_cost_us()
    rows = []
    for size in args.sizes:
        obs_dim, act_dim = SIZES[size]
        dataset = synthetic_dataset(obs_dim, act_dim)
        flow_variants = [{"n_flow_steps": n} for n in args.flow_steps] if args.flow_steps else [{}]
        if args.flow_residual:
            residual = {"policy_kwargs": {"actor_kwargs": {"residual": True}}}
            flow_variants += [{**kwargs, **residual} for kwargs in flow_variants]
        variants = [
            (policy, kwargs)
            for policy in args.policies
            for kwargs in (flow_variants if policy == "FlowPolicy" else [{}])
        ]
        models = [build_model(policy, dataset, args.batch_size, args.bf16, **kwargs) for policy, kwargs in variants]
        # FLOPs are counted uncompiled: compiling changes how the arithmetic runs, not how much there is.
        flops = [step_flops(model) for model in models]
        for model in models:
            model.compile_update = args.compile
        timed = interleaved_rates(models, args.steps, args.repeats)
        measured = zip(variants, models, flops, timed, strict=True)
        for (policy, _), model, model_flops, (rates, warm_up_seconds) in measured:
            median = statistics.median(rates)
            floor = model_flops / (rate * 1e9)
            row = {
                "size": size,
                "policy": policy,
                # The steps the flow runs, whatever set them.
                **({"n_flow_steps": model.actor.n_steps} if policy == "FlowPolicy" else {}),
                **({"residual": True} if getattr(model.actor, "residual", False) else {}),
                "policy_delay": getattr(model, "policy_delay", 1),  # MO-CQL updates its actor at every step
                "steps_per_second": round(median, 2),
                "all_runs": [round(r, 2) for r in rates],
                "gflop_per_step": round(model_flops / 1e9, 4),
                "floor_steps_per_second": round(1 / floor, 1),
                "efficiency": round(floor * median, 3),
                "warm_up_seconds": round(warm_up_seconds, 1),
            }
            if args.profile:
                row.update(step_profile(model))
                row["launch_bound_share"] = round(row["aten_calls_per_step"] * launch_us * 1e-6 * median, 3)
            rows.append(row)
            print(json.dumps(row))
    result = {
        **provenance(),
        "matmul_gflops_256x400x400_fp32": round(rate, 1),
        "launch_cost_us": round(launch_us, 2),
        "bf16": args.bf16,
        "compile_update": args.compile,
        "load_average_after": os.getloadavg(),
        "batch_size": args.batch_size,
        "results": rows,
    }
    write_text_atomic(args.output, json.dumps(result, indent=2) + "\n")
    print(f"matmul rate {rate:.1f} GFLOP/s; wrote {args.output}")


if __name__ == "__main__":
    main()
