"""The residual Flow actor acts as its behaviour flow's Euler output plus (1 - w_bc) times its one-step network's
correction: at w_bc = 1 it is the behaviour flow itself, and training and save and load keep that (ONNX:
tests/persistence/test_onnx_export.py)."""

from __future__ import annotations

import numpy as np
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.policies import FlowActor
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


def _residual_kwargs() -> dict:
    kwargs = small_policy_kwargs("FlowPolicy")
    return {**kwargs, "actor_kwargs": {**kwargs.get("actor_kwargs", {}), "residual": True}}


def test_the_action_is_the_flow_output_plus_the_weighted_correction_by_hand() -> None:
    th.manual_seed(0)
    actor = FlowActor(condition_dim=3, action_dim=2, n_steps=3, hidden_dim=8, n_layers=2, residual=True)
    # The condition's last entry is w_bc: 1, 0.5 and 0.
    condition = th.tensor([[0.3, -0.2, 1.0], [1.5, 0.1, 0.5], [-0.4, 0.4, 0.0]])
    noise = th.tensor([[0.5, -1.0], [0.2, 0.3], [-0.7, 0.6]])
    with th.no_grad():
        flow = actor.flow.sample(condition, noise).numpy()
        correction = actor.one_step(th.cat((condition, noise), dim=1)).numpy()
        expected = np.clip(flow + np.array([[0.0], [0.5], [1.0]]) * correction, -1.0, 1.0)
        np.testing.assert_allclose(actor.sample(condition, noise=noise).numpy(), expected, rtol=1e-6, atol=1e-7)
    # Not a no-op: the correction moves the actions below w_bc = 1.
    assert np.abs(expected[1:] - flow[1:]).max() > 1e-3
    # The distillation is the weighted correction's size: nothing at w_bc = 1.
    distillation = actor.distillation_loss(condition, noise).detach().numpy()
    np.testing.assert_allclose(distillation, ((expected - flow) ** 2).mean(axis=1), rtol=1e-5, atol=1e-8)
    assert distillation[0] == 0.0


def test_the_q_term_trains_the_correction_and_never_the_flow() -> None:
    th.manual_seed(0)
    actor = FlowActor(condition_dim=3, action_dim=2, n_steps=3, hidden_dim=8, n_layers=2, residual=True)
    condition = th.cat((th.randn(16, 2), th.full((16, 1), 0.5)), dim=1)
    actions, _ = actor.actions_and_bc_loss(condition, th.zeros(16, 2))
    actions.sum().backward()
    assert all(p.grad is None for p in actor.flow.parameters())
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in actor.one_step.parameters())


def test_trained_its_imitation_end_acts_as_its_behaviour_flow_and_survives_save_and_load(tmp_path) -> None:
    model = PRMORL(
        "FlowPolicy",
        dataset=tradeoff_dataset(200),
        seed=0,
        use_bf16=False,
        bc_scale=0.1,
        policy_kwargs=_residual_kwargs(),
    )
    model.learn(300)
    observations = tradeoff_dataset(200).observations[:32]
    preferences = np.tile([[0.2, 0.8]], (32, 1))
    imitation, _ = model.predict(observations, preferences, bc_weight=1.0)
    conditions = model._conditions(
        model.policy.normalize_observation(th.as_tensor(observations, dtype=th.float32)),
        th.as_tensor(preferences, dtype=th.float32),
        th.ones(32),
    )
    with th.no_grad():
        flow = model.actor.flow.sample(conditions, th.zeros(32, model.actor.action_dim)).numpy()
    np.testing.assert_allclose(imitation, model.policy.unscale_action(flow), atol=1e-6)
    # Where the Q term weighs, the trained correction moves the action off the flow.
    acting, _ = model.predict(observations, preferences, bc_weight=0.2)
    assert np.abs(acting - imitation).max() > 1e-3

    model.save(tmp_path / "residual.zip")
    loaded = PRMORL.load(tmp_path / "residual.zip")
    assert loaded.actor.residual
    np.testing.assert_array_equal(loaded.predict(observations, preferences, bc_weight=0.2)[0], acting)
