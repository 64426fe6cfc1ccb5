"""``compile_update=True`` computes the same losses and gradients as the uncompiled code, and survives save and load."""

import numpy as np
import pytest
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset
from tests._core_helpers import assert_same_predictions


@pytest.fixture(scope="module")
def compiled() -> PRMORL:
    # Without TD3's target smoothing noise the MSE losses draw no random numbers, so the compiled and the
    # uncompiled code must agree on one batch.
    kwargs = {**small_policy_kwargs("MSEPolicy"), "target_policy_noise": 0.0}
    return PRMORL(
        "MSEPolicy", dataset=tradeoff_dataset(100), batch_size=32, seed=0, device="cpu", compile_update=True,
        policy_kwargs=kwargs,
    )  # fmt: skip


def _loss_and_gradients(loss_of, batch, conditions, network: th.nn.Module) -> tuple[th.Tensor, list[th.Tensor]]:
    network.zero_grad(set_to_none=True)
    loss = loss_of(batch, conditions)[0]
    loss.backward()
    return loss.detach(), [parameter.grad.clone() for parameter in network.parameters()]


def test_compiled_losses_and_gradients_match_uncompiled(compiled):
    critic_loss_of, actor_loss_of = compiled._loss_functions()
    assert critic_loss_of is not compiled._critic_loss
    batch = compiled.replay_buffer.sample(32)
    conditions = compiled._conditions(batch.observations, batch.preferences, batch.bc_weights)
    for eager, fast, network in (
        (compiled._critic_loss, critic_loss_of, compiled.critic),
        (compiled._actor_loss, actor_loss_of, compiled.actor),
    ):
        expected_loss, expected_gradients = _loss_and_gradients(eager, batch, conditions, network)
        loss, gradients = _loss_and_gradients(fast, batch, conditions, network)
        th.testing.assert_close(loss, expected_loss, rtol=1e-5, atol=1e-6)
        for gradient, expected in zip(gradients, expected_gradients, strict=True):
            th.testing.assert_close(gradient, expected, rtol=1e-4, atol=1e-6)


def test_training_uses_the_compiled_losses_and_a_saved_model_compiles_again(compiled, tmp_path):
    before = {key: value.clone() for key, value in compiled.policy.state_dict().items()}
    compiled.learn(4)
    assert any(not th.equal(value, before[key]) for key, value in compiled.policy.state_dict().items())

    # The compiled functions stay out of the file; the flag comes back and compiles again at the next update.
    compiled.save(tmp_path / "compiled.zip")
    loaded = PRMORL.load(tmp_path / "compiled.zip", device="cpu")
    assert loaded.compile_update and loaded._compiled_losses is None
    observations = np.random.default_rng(0).normal(size=(4, compiled.observation_space.shape[0]))
    assert_same_predictions(compiled, loaded, observations, np.array([[0.2, 0.8]] * 4))
    loaded.set_dataset(tradeoff_dataset(100))
    loaded.learn(2)
    assert loaded._compiled_losses is not None
