"""Each baseline beside PRMORL-MSE on the one-step trade-off task of the tests, over several seeds.

The task (:func:`sb3_prmorl.toy.tradeoff_dataset`): one action ``a`` in [-1, 1], rewards
``[-(a - 1)^2, -(a + 1)^2]``, so preference ``w`` is best served by ``a = w1 - w2`` (utility 0 at the ends);
the behaviour data act ``clip(w_b1 - w_b2 + 0.4 * noise)``. For each method: the utility ``w . r(pi(w))`` at
``w = [0, 1]`` and ``[1, 0]`` and the mean over 11 equidistant preferences, as mean +- std over seeds, beside
the behaviour's mean utility near each end and the optimum (0 at the ends, ``-4 w1 w2`` in between). PRMORL
acts at ``w_bc = bc_weight_min`` (as in ``tests/test_toy_tradeoff.py``).

    python benchmarks/baselines_toy.py                    # 3 seeds, 2000 gradient steps
    python benchmarks/baselines_toy.py --seeds 5 --steps 4000
"""

from __future__ import annotations

import argparse
import json
import statistics
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from core import RESULTS, Timer, provenance

from sb3_prmorl import PRMORL
from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.toy import BASELINE_SETTINGS, preference_sweep, small_policy_kwargs, tradeoff_dataset, tradeoff_rewards


def methods() -> dict[str, Callable[[Any, int], Any]]:
    """Name -> a function building the model on a dataset with a seed."""

    def baseline(name: str, **kwargs: Any) -> Callable[[Any, int], Any]:
        cls, settings = BASELINE_SETTINGS[name]
        return lambda dataset, seed: cls(dataset=dataset, seed=seed, **{**settings, **kwargs})

    def prmorl(dataset: Any, seed: int) -> PRMORL:
        return PRMORL(
            "MSEPolicy", dataset=dataset, batch_size=128, seed=seed, policy_kwargs=small_policy_kwargs("MSEPolicy")
        )

    return {
        "BC(P)": baseline("BCP"),
        "BC(P), stored w": baseline("BCP", use_dataset_preferences=True),
        "MORvS(P)": baseline("MORvS"),
        "MO-CQL": baseline("MOCQL"),
        "PRMORL-MSE": prmorl,
    }


def utilities(model: Any) -> np.ndarray:
    """The utility of the model's action at each of 11 preferences from [0, 1] to [1, 0]."""
    observations, preferences = preference_sweep()
    if isinstance(model, PRMORL):
        actions = model.predict(observations, preferences, bc_weight=model.bc_weight_min)[0]
    else:
        actions = model.predict(observations, preferences)[0]
    return (tradeoff_rewards(actions) * preferences).sum(axis=1)


def summary(values: list[float]) -> str:
    """``mean +- std`` with 3 decimals."""
    spread = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{statistics.mean(values):+.3f} +- {spread:.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=2000, help="gradient steps per model")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1 avoids oversubscription)")
    parser.add_argument("--output", type=Path, default=RESULTS / "toy_checks" / "baselines_toy.json")
    args = parser.parse_args()
    th.set_num_threads(args.threads)

    dataset = tradeoff_dataset()
    behaviour_utility = (dataset.rewards * dataset.behaviour_preferences).sum(axis=1)
    behaviour = {}
    for label, w1 in (("w=[0,1]", 0.0), ("w=[1,0]", 1.0)):
        near = np.abs(dataset.behaviour_preferences[:, 0] - w1) < 0.1
        behaviour[label] = float(behaviour_utility[near].mean())

    results: dict[str, dict[str, list[float]]] = {}
    for name, build in methods().items():
        runs: dict[str, list[float]] = {"w=[0,1]": [], "w=[1,0]": [], "mean over 11 w": [], "seconds": []}
        for seed in range(args.seeds):
            with Timer() as timer:
                model = build(dataset, seed)
                model.learn(args.steps, log_interval=0)
            runs["seconds"].append(timer.seconds)
            values = utilities(model)
            runs["w=[0,1]"].append(float(values[0]))
            runs["w=[1,0]"].append(float(values[-1]))
            runs["mean over 11 w"].append(float(values.mean()))
        results[name] = runs
        print(
            f"{name:18s} w=[0,1] {summary(runs['w=[0,1]'])}   w=[1,0] {summary(runs['w=[1,0]'])}   "
            f"mean over 11 w {summary(runs['mean over 11 w'])}   ({statistics.mean(runs['seconds']):.1f} s a run)",
            flush=True,
        )
    ends = f"w=[0,1] {behaviour['w=[0,1]']:+.3f}            w=[1,0] {behaviour['w=[1,0]']:+.3f}"
    print(f"{'behaviour (data)':18s} {ends}")
    # a = w1 - w2 gives w . r = -4 w1 w2.
    optimum = float(np.mean([-4.0 * w1 * (1.0 - w1) for w1 in np.linspace(0, 1, 11)]))
    print(f"{'optimum':18s} w=[0,1] +0.000            w=[1,0] +0.000            mean over 11 w {optimum:+.3f}")
    report = {
        "task": "sb3_prmorl.toy.tradeoff_dataset (1500 one-step trajectories, noise 0.4); optimum 0 at the ends",
        "seeds": args.seeds,
        "gradient_steps": args.steps,
        "torch_threads": args.threads,
        "behaviour_near_ends": behaviour,
        "optimum_mean_over_11_w": optimum,
        "methods": results,
        **provenance(),
    }
    write_text_atomic(args.output, json.dumps(report, indent=2))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
