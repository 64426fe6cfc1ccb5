"""The actor loss (Eq. 14) on a hand-built batch and critic: ``mean[-(1 - w_bc) lambda w . Q + w_bc eta L_bc]``."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from torch import nn

from sb3_prmorl import PRMORL
from sb3_prmorl.buffers import discounted_returns_to_go
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset

ETA = 2.0
PREFERENCES = th.tensor([[1.0, 0.0], [0.5, 0.5], [0.2, 0.8], [0.9, 0.1]])


class ActionCritic(nn.Module):
    """Two members whose value vectors are positive affine functions of the action, times ``scale``."""

    def __init__(self, scale: float) -> None:
        super().__init__()
        self.scale = scale

    def forward(self, inputs: th.Tensor, members: slice = slice(None), detach_params: bool = False) -> th.Tensor:
        action = inputs[:, -1:]
        first = th.cat((3.0 + action, 2.0 - action), dim=1)
        second = th.cat((1.0 + 2.0 * action, 5.0 - action), dim=1)
        return self.scale * th.stack((first, second))[members]


def small_model(policy: str) -> PRMORL:
    """A float32 model of ``policy`` with eta :data:`ETA` on a few trade-off trajectories."""
    return PRMORL(
        policy,
        dataset=tradeoff_dataset(50),
        bc_scale=ETA,
        use_bf16=False,
        seed=0,
        policy_kwargs=small_policy_kwargs(policy),
    )


@pytest.fixture(scope="module")
def model() -> PRMORL:
    return small_model("MSEPolicy")


def actor_loss(model: PRMORL, critic_scale: float, bc_weights: list[float]):
    """``_actor_loss`` on the dataset's first four transitions at :data:`PREFERENCES`, and the actor's actions."""
    model.critic = ActionCritic(critic_scale)
    batch = model.replay_buffer.gather(th.arange(4))._replace(
        preferences=PREFERENCES, bc_weights=th.tensor(bc_weights).unsqueeze(1)
    )
    conditions = model._conditions(batch.observations, batch.preferences, batch.bc_weights)
    with th.no_grad():
        loss, bc_loss, scale = model._actor_loss(batch, conditions)
        actions = model.actor.sample(conditions)
    return loss.item(), bc_loss.item(), scale.item(), actions.numpy(), batch.actions.numpy()


def member_utilities(actions: np.ndarray, critic_scale: float = 1.0) -> np.ndarray:
    """``w . Q_m(s, a)`` of both :class:`ActionCritic` members, shape ``(2, batch)``; TD3+BC scores with the first."""
    first = critic_scale * np.concatenate((3.0 + actions, 2.0 - actions), axis=1)
    second = critic_scale * np.concatenate((1.0 + 2.0 * actions, 5.0 - actions), axis=1)
    return np.stack([(values * PREFERENCES.numpy()).sum(axis=1) for values in (first, second)])


@pytest.mark.parametrize("critic_scale", [1.0, 1000.0])
def test_lambda_makes_the_q_term_scale_free(model, critic_scale):
    # With w_bc = 0 the loss is -mean(w . Q) / mean|w . Q|: -1 for positive values, however large they are.
    loss, _, scale, actions, _ = actor_loss(model, critic_scale, [0.0] * 4)
    assert scale == pytest.approx(1.0 / member_utilities(actions, critic_scale)[0].mean(), rel=1e-5)
    assert loss == pytest.approx(-1.0, rel=1e-5)


def test_each_row_weighs_q_by_one_minus_w_bc_and_bc_by_w_bc(model):
    bc_weights = np.array([0.2, 0.5, 0.9, 1.0])
    loss, bc_loss, scale, actions, data_actions = actor_loss(model, 10.0, bc_weights.tolist())
    utilities = member_utilities(actions, 10.0)[0]
    behaviour_cloning = ((actions - data_actions) ** 2).mean(axis=1)
    q_term, bc_term = -scale * utilities, ETA * behaviour_cloning
    expected = np.mean((1.0 - bc_weights) * q_term + bc_weights * bc_term)
    swapped = np.mean(bc_weights * q_term + (1.0 - bc_weights) * bc_term)
    assert abs(expected - swapped) > 0.1, "the batch should tell the two weightings apart"
    assert scale == pytest.approx(1.0 / np.abs(utilities).mean(), rel=1e-5)
    assert bc_loss == pytest.approx(behaviour_cloning.mean(), rel=1e-5)
    assert loss == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("critic_scale", [1.0, 1000.0])
def test_flow_q_term_is_normalised_and_trains_the_one_step_policy_only(critic_scale):
    model = small_model("FlowPolicy")
    model.critic = ActionCritic(critic_scale)
    batch = model.replay_buffer.gather(th.arange(4))._replace(preferences=PREFERENCES, bc_weights=th.zeros(4, 1))
    conditions = model._conditions(batch.observations, batch.preferences, batch.bc_weights)
    loss, _, _ = model._actor_loss(batch, conditions)
    # With w_bc = 0: -mean(w . Q) / mean|w . Q| = -1 for positive values, as for the other regularisers.
    assert loss.item() == pytest.approx(-1.0, rel=1e-5)
    loss.backward()
    assert all(p.grad.abs().sum() > 0 for p in model.actor.one_step.parameters())
    assert all(p.grad is None or not p.grad.any() for p in model.actor.flow.parameters())
    # With w_bc = 1 only eta times the behaviour-cloning term is left.
    with th.no_grad():
        loss, bc_loss, _ = model._actor_loss(batch._replace(bc_weights=th.ones(4, 1)), conditions)
    assert loss.item() == pytest.approx(ETA * bc_loss.item(), rel=1e-5)


@pytest.mark.parametrize("actor_value", ["first", "min", "mean"])
def test_actor_value_chooses_which_members_score_the_actor(actor_value):
    model = small_model("MSEPolicy")
    model.actor_value = actor_value
    # w_bc = 0.5 on every row: the loss is half the Q term plus half the BC term, whose lambda is mean |utility|.
    loss, bc_loss, scale, actions, _ = actor_loss(model, 1.0, [0.5] * 4)
    utilities = member_utilities(actions)
    expected_utility = {"first": utilities[0], "min": utilities.min(axis=0), "mean": utilities.mean(axis=0)}
    utility = expected_utility[actor_value]
    assert not np.allclose(expected_utility["min"], expected_utility["first"]), "the members should disagree"
    assert scale == pytest.approx(1.0 / np.abs(utility).mean(), rel=1e-5)
    assert loss == pytest.approx(np.mean(0.5 * -scale * utility + 0.5 * ETA * bc_loss), rel=1e-5)


def test_an_unknown_actor_value_is_refused():
    with pytest.raises(ValueError, match="actor_value must be one of"):
        PRMORL("MSEPolicy", dataset=tradeoff_dataset(20), actor_value="max")


@pytest.mark.parametrize("critic_scale", [1.0, 1000.0])
def test_lambda_from_the_returns_ignores_the_critics_scale(critic_scale):
    model = small_model("MSEPolicy")
    model.lambda_from = "returns"
    model._build_buffer()
    loss, _, scale, actions, _ = actor_loss(model, critic_scale, [0.0] * 4)
    returns = discounted_returns_to_go(model.dataset, model.gamma)[:4]
    expected_scale = 1.0 / np.abs((returns * PREFERENCES.numpy()).sum(axis=1)).mean()
    assert scale == pytest.approx(expected_scale, rel=1e-5)
    # With w_bc = 0 the Q term now grows with the critic's values rather than staying at -1.
    assert loss == pytest.approx(-expected_scale * member_utilities(actions, critic_scale)[0].mean(), rel=1e-5)


def test_an_unknown_lambda_source_is_refused():
    with pytest.raises(ValueError, match="lambda_from must be one of"):
        PRMORL("MSEPolicy", dataset=tradeoff_dataset(20), lambda_from="target")
