"""The one-step policy's regulariser pulls it to the flow's Euler output for the same noise, and nothing
back-propagates through the Euler chain (Flow Q-learning's distillation loss), checked against a hand computation."""

import numpy as np
import torch as th
from torch import nn

from sb3_prmorl.policies import FlowActor

N_STEPS = 3


class KnownVelocity(nn.Module):
    """``v(x, t, c) = c - x + t``: a velocity whose Euler chain is easy to write out by hand."""

    def forward(self, x: th.Tensor, times: th.Tensor, condition: th.Tensor) -> th.Tensor:
        return condition - x + times


def euler_by_hand(noise: np.ndarray, condition: np.ndarray) -> np.ndarray:
    """The chain of :class:`KnownVelocity` from ``x_0 = noise`` at ``t = 0, 1/3, 2/3``, clipped to [-1, 1]."""
    x = noise.copy()
    for k in range(N_STEPS):
        x = x + (condition - x + k / N_STEPS) / N_STEPS
    return np.clip(x, -1.0, 1.0)


def test_distillation_loss_is_the_distance_to_the_flow_output_for_the_same_noise():
    th.manual_seed(0)
    actor = FlowActor(condition_dim=2, action_dim=2, n_steps=N_STEPS, hidden_dim=4, n_layers=1, prediction="velocity")
    actor.flow.velocity = KnownVelocity()
    # Conditions and noise large enough that some chains end beyond the clip.
    condition = th.tensor([[0.3, -0.2], [1.5, 0.1], [-2.0, 0.4]])
    noise = th.tensor([[0.5, -1.0], [2.0, 0.3], [-0.7, 1.2]])
    target = euler_by_hand(noise.numpy(), condition.numpy())
    assert np.any(np.abs(target) == 1.0) and np.any(np.abs(target) < 1.0)
    with th.no_grad():
        np.testing.assert_allclose(actor.flow.sample(condition, noise).numpy(), target, rtol=1e-6, atol=1e-6)
        one_step = actor.one_step(th.cat((condition, noise), dim=1)).numpy()
        expected = ((one_step - target) ** 2).mean(axis=1)
        np.testing.assert_allclose(actor.distillation_loss(condition, noise).numpy(), expected, rtol=1e-6)


def test_no_gradient_runs_through_the_euler_chain():
    th.manual_seed(0)
    actor = FlowActor(condition_dim=2, action_dim=2, n_steps=N_STEPS, hidden_dim=8, n_layers=2)
    actor.distillation_loss(th.randn(16, 2), th.randn(16, 2)).mean().backward()
    assert all(p.grad is None for p in actor.flow.parameters())
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in actor.one_step.parameters())
    # The behaviour-cloning term trains both: the flow by flow matching, the one-step policy by distillation.
    actor.zero_grad(set_to_none=True)
    actor.bc_loss(th.randn(16, 2), th.rand(16, 2) * 2 - 1).mean().backward()
    assert all(p.grad is not None for p in actor.parameters())


def test_flow_matching_loss_by_hand():
    th.manual_seed(0)
    actor = FlowActor(condition_dim=2, action_dim=2, n_steps=N_STEPS, hidden_dim=4, n_layers=1, prediction="velocity")
    actor.flow.velocity = KnownVelocity()
    condition = th.tensor([[0.3, -0.2], [1.5, 0.1]])
    actions, noise, times = (
        th.tensor([[0.8, -0.5], [0.1, 0.9]]),
        th.tensor([[0.5, -1.0], [2.0, 0.3]]),
        th.tensor([[0.25], [0.9]]),
    )
    a, z, t, c = actions.numpy(), noise.numpy(), times.numpy(), condition.numpy()
    path = (1.0 - t) * z + t * a
    expected = ((c - path + t - (a - z)) ** 2).mean(axis=1)
    np.testing.assert_allclose(actor.flow.loss(actions, condition, noise, times).numpy(), expected, rtol=1e-6)
    # The action form regresses the network's output on the data action itself.
    actor.flow.prediction = "action"
    expected = ((c - path + t - a) ** 2).mean(axis=1)
    np.testing.assert_allclose(actor.flow.loss(actions, condition, noise, times).numpy(), expected, rtol=1e-6)


def test_the_action_form_integrates_the_velocity_of_its_predicted_action():
    # Output a_hat(x, t, c) = c - x + t, taken as the clean action: velocity (a_hat - x) / (1 - t).
    actor = FlowActor(condition_dim=2, action_dim=2, n_steps=N_STEPS, hidden_dim=4, n_layers=1, prediction="action")
    actor.flow.velocity = KnownVelocity()
    condition = th.tensor([[0.3, -0.2], [0.5, 0.1]])
    noise = th.tensor([[0.5, -1.0], [0.2, 0.3]])
    x, c = noise.numpy().copy(), condition.numpy()
    for k in range(N_STEPS):
        t = k / N_STEPS
        x = x + ((c - x + t) - x) / (1.0 - t) / N_STEPS
    with th.no_grad():
        np.testing.assert_allclose(actor.flow.sample(condition, noise).numpy(), np.clip(x, -1, 1), rtol=1e-5)


class ScaledNoise(nn.Module):
    """A one-step policy ``mu(c, z) = 0.1 z``: its action gives back the noise it was fed."""

    def forward(self, inputs: th.Tensor) -> th.Tensor:
        return 0.1 * inputs[:, -2:]


def test_the_q_term_action_and_the_distillation_come_from_the_same_noise():
    # FQL's actor loss: one pass of mu(s, z) is both the action the critic scores and the distilled output.
    th.manual_seed(0)
    actor = FlowActor(condition_dim=2, action_dim=2, n_steps=N_STEPS, hidden_dim=4, n_layers=1, prediction="velocity")
    actor.flow.velocity = KnownVelocity()
    actor.one_step = ScaledNoise()
    actor.flow.loss = lambda actions, condition: th.zeros(len(actions))  # leave the distillation alone
    condition = th.randn(64, 2)
    actions, bc_loss = actor.actions_and_bc_loss(condition, th.zeros(64, 2))
    noise = actions.numpy() / 0.1
    expected = ((actions.numpy() - euler_by_hand(noise, condition.numpy())) ** 2).mean(axis=1)
    np.testing.assert_allclose(bc_loss.numpy(), expected, rtol=1e-5, atol=1e-7)
