"""PRMORL.n_action_candidates: setting it changes how many actions the Diffusion policy samples, at once and
after save/load."""

import numpy as np
import pytest
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


@pytest.fixture(scope="module")
def model():
    return PRMORL(
        "DiffusionPolicy", dataset=tradeoff_dataset(50), n_action_candidates=4, use_bf16=False, seed=0,
        policy_kwargs=small_policy_kwargs("DiffusionPolicy"),
    )  # fmt: skip


def sampled_rows(model: PRMORL, monkeypatch: pytest.MonkeyPatch) -> int:
    """Rows the actor's reverse chain draws for one predict of 3 states."""
    rows = []
    sample = model.policy.actor.sample

    def counting(condition: th.Tensor, *args, **kwargs) -> th.Tensor:
        rows.append(condition.shape[0])
        return sample(condition, *args, **kwargs)

    monkeypatch.setattr(model.policy.actor, "sample", counting)
    model.predict(np.zeros((3, model.observation_space.shape[0]), dtype=np.float32), np.full((3, 2), 0.5))
    monkeypatch.undo()
    return sum(rows)


def test_setting_it_changes_the_sampled_candidates(model, monkeypatch, tmp_path):
    assert sampled_rows(model, monkeypatch) == 3 * 4
    model.n_action_candidates = 7
    assert sampled_rows(model, monkeypatch) == 3 * 7

    model.save(tmp_path / "model.zip")
    loaded = PRMORL.load(tmp_path / "model.zip")
    assert loaded.n_action_candidates == 7 and sampled_rows(loaded, monkeypatch) == 3 * 7
    # load's keyword arguments change it as they change any attribute.
    assert sampled_rows(PRMORL.load(tmp_path / "model.zip", n_action_candidates=2), monkeypatch) == 3 * 2


@pytest.mark.parametrize("value", [0, -3, 2.5])
def test_a_bad_count_is_refused(model, value):
    with pytest.raises(ValueError, match="n_action_candidates must be a positive integer"):
        model.n_action_candidates = value
