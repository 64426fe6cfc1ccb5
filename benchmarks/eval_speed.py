"""Env steps per second of the batched Pareto-front evaluation against one preference at a time.

The paper's protocol is 101 preferences x 5 episodes. ``evaluate_pareto_front`` runs all 505 episodes in one
batched rollout (one policy call per time step); the alternative runs 101 rollouts of 5 episodes. The policy is
a fixed random linear map of ``[obs, w, w_bc]`` (the network's cost is not what is measured), on
``MO-HalfCheetah-v2``. Reports the median of ``--repeats`` runs of each, after one untimed warm-up run that
creates the envs, and the machine's load average (other jobs on the same cores slow both ways).

    python benchmarks/eval_speed.py                         # 200-step episodes, 3 repeats
    python benchmarks/eval_speed.py --max-steps 500 --repeats 5 --backend auto
    python benchmarks/eval_speed.py --policy MSEPolicy        # an (untrained) PRMORL network at SPEC's sizes
    python benchmarks/eval_speed.py --policy DiffusionPolicy --max-steps 50 --repeats 1
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from core import RESULTS, Timer, provenance
from speed import synthetic_dataset

import sb3_prmorl.envs  # noqa: F401  (registers the MO-* ids)
from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.evaluation import evaluate_pareto_front
from sb3_prmorl.preferences import evaluation_preferences
from sb3_prmorl.prmorl import PRMORL


class LinearModel:
    """A fixed random linear policy ``tanh(W [obs, w, w_bc])`` with PRMORL's evaluation interface."""

    takes_bc_weight = True  # acts with w_bc, as PRMORL does

    def __init__(self, env_id: str, scale: float, seed: int = 0) -> None:
        env = gym.make(env_id)
        self.env_id = env_id
        self.n_objectives = int(env.unwrapped.reward_space.shape[0])
        self.bc_weight_min = 0.2
        self.bc_weights = None
        obs_dim = env.observation_space.shape[0]
        act_dim = env.action_space.shape[0]
        env.close()
        rng = np.random.default_rng(seed)
        self.weights = rng.normal(scale=scale, size=(obs_dim + self.n_objectives + 1, act_dim)).astype(np.float32)

    def predict_batch(self, observations, preferences, bc_weights, deterministic=True):
        inputs = np.concatenate((observations, preferences, np.asarray(bc_weights)[:, None]), axis=1)
        return np.tanh(inputs.astype(np.float32) @ self.weights)


def untrained_model(env_id: str, policy: str, **kwargs: Any) -> PRMORL:
    """
    An untrained PRMORL of SPEC's sizes for the env, on random transitions (acting costs the same before and after
    training).

    :param kwargs: further PRMORL arguments
    """
    env = gym.make(env_id)
    dataset = synthetic_dataset(env.observation_space.shape[0], env.action_space.shape[0])
    env.close()
    dataset.env_id = env_id
    return PRMORL(policy, dataset=dataset, seed=0, device="cpu", **kwargs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="MO-HalfCheetah-v2")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--max-steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--backend", default="auto")
    # Small weights keep the cheetah from flipping (a pitch past 50 degrees ends the episode), so episodes
    # run to max_steps and the steps/s are those of full-length evaluation.
    parser.add_argument("--weight-scale", type=float, default=0.02)
    parser.add_argument(
        "--policy",
        default="linear",
        help="'linear', or a PRMORL policy (MSEPolicy, CVAEPolicy, DiffusionPolicy, FlowPolicy)",
    )
    parser.add_argument("--bf16", action="store_true", help="act under bfloat16 autocast (PRMORL policies)")
    parser.add_argument("--threads", type=int, help="torch threads (default: torch's)")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    if args.threads:
        th.set_num_threads(args.threads)
    if args.out is None:
        suffix = "" if args.policy == "linear" else f"_{args.policy}{'_bf16' if args.bf16 else ''}"
        args.out = RESULTS / "eval_speed" / f"eval_speed{suffix}.json"

    model = (
        LinearModel(args.env, args.weight_scale)
        if args.policy == "linear"
        else untrained_model(args.env, args.policy, use_bf16=args.bf16)
    )
    prefs = evaluation_preferences(model.n_objectives)
    common = dict(n_episodes=args.episodes, bc_weight=0.5, max_steps=args.max_steps, backend=args.backend)

    def batched() -> int:
        return int(evaluate_pareto_front(model, args.env, preferences=prefs, **common).episode_lengths.sum())

    def one_at_a_time() -> int:
        results = [evaluate_pareto_front(model, args.env, preferences=pref[None], **common) for pref in prefs]
        return int(sum(result.episode_lengths.sum() for result in results))

    timings: dict[str, list[float]] = {}
    steps: dict[str, int] = {}
    for name, run in (("batched", batched), ("one_preference_at_a_time", one_at_a_time)):
        run()  # warm-up: fills the env cache (creating 505 MuJoCo envs is not what is measured)
        timings[name] = []
        for _ in range(args.repeats):
            with Timer() as timer:
                # Episodes can end early (a flipped cheetah terminates), so the steps are counted, not assumed.
                steps[name] = run()
            timings[name].append(timer.seconds)
        median = statistics.median(timings[name])
        print(f"{name:>26}: median {median:.2f} s, {steps[name]:,} env steps, {steps[name] / median:,.0f} steps/s")

    report = {
        "env": args.env,
        "preferences": len(prefs),
        "episodes_per_preference": args.episodes,
        "max_steps": args.max_steps,
        "backend": args.backend,
        "policy": args.policy,
        "bf16": args.bf16,
        "torch_threads": th.get_num_threads(),
        "weight_scale": args.weight_scale if args.policy == "linear" else None,
        # The two ways reset with different seeds (seeds follow the preference's index), so their counts differ.
        "env_steps_per_run": steps,
        "env_steps_upper_bound": len(prefs) * args.episodes * args.max_steps,
        "seconds": timings,
        "env_steps_per_second_median": {k: steps[k] / statistics.median(v) for k, v in timings.items()},
        "speedup_median": (steps["batched"] / statistics.median(timings["batched"]))
        / (steps["one_preference_at_a_time"] / statistics.median(timings["one_preference_at_a_time"])),
        **provenance(),
        "load_average_after": os.getloadavg(),
    }
    write_text_atomic(args.out, json.dumps(report, indent=1))
    print(f"speed-up in steps/s {report['speedup_median']:.1f}x; written to {args.out}")


if __name__ == "__main__":
    main()
