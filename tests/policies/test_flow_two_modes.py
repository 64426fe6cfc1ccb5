"""The Flow policy's behaviour flow learns a two-mode action distribution that a squared-error fit averages away."""

import pytest
import torch as th

from sb3_prmorl.policies import FlowActor, MSEActor

MODES = 0.8
N_SAMPLES = 2000


def fit(actor: th.nn.Module, steps: int = 400, batch: int = 256) -> None:
    """Train ``actor`` on its behaviour-cloning loss alone, at one state, on actions +-0.8 with equal probability."""
    optimizer = th.optim.Adam(actor.parameters(), lr=3e-3)
    condition = th.zeros(batch, 1)
    for _ in range(steps):
        actions = MODES * (2.0 * th.randint(0, 2, (batch, 1)).float() - 1.0)
        loss = actor.bc_loss(condition, actions).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()


def mass(actions: th.Tensor) -> tuple[float, float, float]:
    """Shares of actions near -0.8, near +0.8 and in the middle ``|a| < 0.4``."""
    return (
        ((actions + MODES).abs() < 0.2).float().mean().item(),
        ((actions - MODES).abs() < 0.2).float().mean().item(),
        (actions.abs() < 0.4).float().mean().item(),
    )


@pytest.mark.parametrize("prediction", ["action", "velocity"])
def test_flow_and_one_step_policy_reproduce_both_modes(prediction):
    th.manual_seed(0)
    actor = FlowActor(condition_dim=1, action_dim=1, n_steps=10, hidden_dim=64, n_layers=2, prediction=prediction)
    # The action form weighs the late, mode-splitting part of the path less and needs more steps (at 400, 0.35 and
    # 0.46 of the samples at the modes, 0.11 between them).
    fit(actor, steps=800)
    condition = th.zeros(N_SAMPLES, 1)
    with th.no_grad():
        flow_actions = actor.flow.sample(condition)
        one_step_actions = actor.sample(condition)
    low, high, middle = mass(flow_actions)
    assert low > 0.35 and high > 0.35 and middle < 0.1, (low, high, middle)
    # The one-step policy, distilled from the flow for the same noise, maps z to both modes too (a steep map that
    # it learns more slowly than the flow).
    low, high, middle = mass(one_step_actions)
    assert low > 0.25 and high > 0.25 and middle < 0.3, (low, high, middle)
    # The same state, fitted by squared error: every action lands between the modes.
    squared_error = MSEActor(1, 1, net_arch=(64, 64))
    fit(squared_error, steps=200)
    with th.no_grad():
        assert mass(squared_error.sample(condition))[2] == 1.0
