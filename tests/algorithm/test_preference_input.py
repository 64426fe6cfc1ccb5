"""PRMORL's networks see (w, w_bc) by default and the paper's w_hat with preference_input="augmented"."""

import numpy as np
import pytest
import torch as th

from sb3_prmorl import PAPER_SETTINGS, PRMORL
from sb3_prmorl.preferences import preference_features
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


def test_features_by_hand():
    w = th.tensor([[0.25, 0.75], [1.0, 0.0]])
    w_bc = th.tensor([0.2, 0.6])
    th.testing.assert_close(preference_features(w, w_bc, "separate"), th.tensor([[0.25, 0.75, 0.2], [1.0, 0.0, 0.6]]))
    th.testing.assert_close(preference_features(w, w_bc, "augmented"), th.tensor([[0.2, 0.6, 0.2], [0.4, 0.0, 0.6]]))
    with pytest.raises(ValueError, match="preference_input"):
        preference_features(w, w_bc, "scaled")


@pytest.mark.parametrize("mode", ["separate", "augmented"])
def test_training_and_acting_feed_the_chosen_features(mode):
    model = PRMORL(
        "MSEPolicy",
        dataset=tradeoff_dataset(50),
        batch_size=8,
        seed=0,
        preference_input=mode,
        policy_kwargs=small_policy_kwargs("MSEPolicy"),
    )
    seen = []
    model.actor.net.register_forward_hook(lambda module, inputs, output: seen.append(inputs[0].detach().clone()))
    obs = np.zeros((1, 2), dtype=np.float32)
    model.predict_batch(obs, np.array([[0.25, 0.75]]), np.array([0.6]))
    expected = {"separate": [0.25, 0.75, 0.6], "augmented": [0.1, 0.3, 0.6]}[mode]
    np.testing.assert_allclose(seen[-1][0, -3:].numpy(), expected, atol=1e-6)
    model.train(gradient_steps=2, batch_size=8)  # every training input carries the same features
    batch_inputs = seen[-1][:, -3:]
    assert batch_inputs.shape[0] == 8
    preferences_part = batch_inputs[:, :2].sum(dim=1)
    if mode == "separate":
        th.testing.assert_close(preferences_part, th.ones(8))
    else:
        th.testing.assert_close(preferences_part, 1.0 - batch_inputs[:, 2])


def test_paper_settings_are_accepted_and_saved(tmp_path):
    model = PRMORL("MSEPolicy", dataset=tradeoff_dataset(50), batch_size=8, **PAPER_SETTINGS)
    model.save(tmp_path / "m.zip")
    loaded = PRMORL.load(tmp_path / "m.zip")
    assert loaded.preference_input == "augmented" and loaded.lr_decay_steps == 1_000_000


def test_unknown_preference_input_is_refused():
    with pytest.raises(ValueError, match="preference_input"):
        PRMORL("MSEPolicy", dataset=tradeoff_dataset(50), preference_input="w_hat")
