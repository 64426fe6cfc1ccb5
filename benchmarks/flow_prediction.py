"""
How fast the Flow policy's behaviour flow learns the data's conditional actions, per output form, against a
squared-error MLP: behaviour cloning alone, on PRMORL's own batches and conditions ``[state, w, w_bc = 1]``.

For each model and number of steps: the squared distance of its action to the data action on 4,096 held-out
transitions (the flow's Euler output at ``z = 0``), and how far that action moves when the preference is flipped
(``w -> 1 - w``), the part of the action that a preference-conditioned policy must learn. The flow's two forms are
:class:`~sb3_prmorl.flow.FlowMatching`'s ``prediction="action"`` and ``"velocity"`` (FQL's); the MLP is 3 x 256
ReLU with a tanh output, trained on the squared error.

    python benchmarks/flow_prediction.py --dataset benchmarks/cache/MO-HalfCheetah-v2_1000_amateur_uniform.h5
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch as th
from core import RESULTS, add_thread_option, provenance
from torch import nn

from sb3_prmorl import PRMORL, load_dataset
from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.flow import PREDICTIONS, FlowMatching


def squared_error_mlp(condition_dim: int, action_dim: int) -> nn.Module:
    """3 x 256 ReLU with a tanh output, the size of the flow's network."""
    return nn.Sequential(
        nn.Linear(condition_dim, 256),
        nn.ReLU(),
        nn.Linear(256, 256),
        nn.ReLU(),
        nn.Linear(256, 256),
        nn.ReLU(),
        nn.Linear(256, action_dim),
        nn.Tanh(),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, required=True)
    parser.add_argument("--steps", nargs="+", type=int, default=[500, 1000, 3000])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=RESULTS / "flow_prediction" / "flow_prediction.json")
    add_thread_option(parser)
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    # A PRMORL model only for its buffer: its batches carry the preferences PRMORL trains at.
    model = PRMORL("MSEPolicy", dataset=load_dataset(args.dataset), seed=args.seed, device="cpu", verbose=0)

    def batch(n: int) -> tuple[th.Tensor, th.Tensor]:
        sample = model.replay_buffer.sample(n)
        bc_weights = th.ones_like(sample.bc_weights)
        return model._conditions(sample.observations, sample.preferences, bc_weights), sample.actions

    th.manual_seed(args.seed)
    test_conditions, test_actions = batch(4096)
    flipped = test_conditions.clone()
    n_objectives = model.n_objectives
    # [state, w, w_bc]: w sits just before the last column.
    flipped[:, -n_objectives - 1 : -1] = 1.0 - flipped[:, -n_objectives - 1 : -1]
    condition_dim, action_dim = test_conditions.shape[1], test_actions.shape[1]
    rows = []
    for name in ("mlp", *PREDICTIONS):
        th.manual_seed(args.seed)
        if name == "mlp":
            net: nn.Module = squared_error_mlp(condition_dim, action_dim)
        else:
            net = FlowMatching(condition_dim, action_dim, prediction=name)
        optimizer = th.optim.Adam(net.parameters(), lr=3e-4)

        def act(conditions: th.Tensor, net: nn.Module = net, name: str = name) -> th.Tensor:
            return net(conditions) if name == "mlp" else net.sample(conditions, th.zeros(len(conditions), action_dim))

        for step in range(1, max(args.steps) + 1):
            conditions, actions = batch(256)
            loss = (net(conditions) - actions).pow(2).mean() if name == "mlp" else net.loss(actions, conditions).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            if step in args.steps:
                with th.no_grad():
                    predicted = act(test_conditions)
                    row = {
                        "model": name,
                        "step": step,
                        "action_error": round(float((predicted - test_actions).pow(2).mean()), 5),
                        "preference_flip_change": round(float((predicted - act(flipped)).pow(2).mean()), 5),
                    }
                print(row, flush=True)
                rows.append(row)
    write_text_atomic(args.out, json.dumps({"dataset": str(args.dataset), "rows": rows, **provenance()}, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
