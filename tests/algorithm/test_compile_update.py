"""``compile_update=True`` runs the same update as the uncompiled code, and survives save and load."""

import numpy as np
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset
from tests._core_helpers import assert_same_predictions


def _model(compile_update: bool) -> PRMORL:
    # Without TD3's target smoothing noise the MSE update draws no random numbers inside the losses, so the
    # compiled and the uncompiled update see the same batches and must reach the same parameters.
    kwargs = {**small_policy_kwargs("MSEPolicy"), "target_policy_noise": 0.0}
    return PRMORL(
        "MSEPolicy",
        dataset=tradeoff_dataset(100),
        batch_size=32,
        seed=0,
        device="cpu",
        compile_update=compile_update,
        policy_kwargs=kwargs,
    )


def test_compiled_update_matches_uncompiled(tmp_path):
    eager, compiled = _model(False), _model(True)
    eager.learn(6)
    compiled.learn(6)
    assert compiled._compiled_losses is not None and eager._compiled_losses is None
    expected, actual = eager.policy.state_dict(), compiled.policy.state_dict()
    assert any(not th.equal(value, _model(False).policy.state_dict()[key]) for key, value in expected.items())
    for key, value in expected.items():
        th.testing.assert_close(actual[key], value, rtol=1e-4, atol=1e-5, msg=key)

    # The compiled functions stay out of the file; the flag comes back and compiles again on the next update.
    compiled.save(tmp_path / "compiled.zip")
    loaded = PRMORL.load(tmp_path / "compiled.zip", device="cpu")
    assert loaded.compile_update and loaded._compiled_losses is None
    observations = np.random.default_rng(0).normal(size=(4, compiled.observation_space.shape[0]))
    assert_same_predictions(compiled, loaded, observations, np.array([[0.2, 0.8]] * 4))
    loaded.set_dataset(tradeoff_dataset(100))
    loaded.learn(2)
    assert loaded._compiled_losses is not None
