"""Every kind of model this project saves loads without cloudpickle and with weights-only tensors, unchanged."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

from sb3_prmorl import PRMORL, BCWeightTable
from sb3_prmorl.safe_pickle import load_policy
from sb3_prmorl.toy import BASELINE_SETTINGS, small_policy_kwargs, tradeoff_dataset
from tests._baseline_helpers import make_baseline

#: The cloudpickle module through which SB3 unpickles saved attributes (a dependency of SB3, not ours).
from tests._core_helpers import assert_same_predictions

#: The cloudpickle module through which SB3 unpickles saved attributes (a dependency of SB3, not ours).
CLOUDPICKLE = "stable_baselines3.common.save_util.cloudpickle"
KINDS = ["MSEPolicy", "CVAEPolicy", "DiffusionPolicy", "MSEPolicy adapted", *BASELINE_SETTINGS]


def make_model(kind: str):
    if kind in BASELINE_SETTINGS:
        return make_baseline(kind, n_trajectories=100)
    policy = kind.split()[0]
    model = PRMORL(
        policy, dataset=tradeoff_dataset(100), batch_size=32, seed=0, policy_kwargs=small_policy_kwargs(policy)
    )
    if kind.endswith("adapted"):
        model.bc_weights = BCWeightTable([[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]], [0.3, 0.6, 0.9], {"method": "test"})
    return model


@pytest.fixture
def no_code_from_files(monkeypatch):
    """Fail on any cloudpickle load, and on any torch.load that is not weights-only; count the torch loads."""
    torch_loads = []
    original_load = th.load

    def refuse(*args, **kwargs):
        raise AssertionError("cloudpickle.loads was called while loading a model")

    def weights_only_load(*args, **kwargs):
        assert kwargs.get("weights_only") is True, kwargs
        torch_loads.append(kwargs)
        return original_load(*args, **kwargs)

    monkeypatch.setattr(f"{CLOUDPICKLE}.loads", refuse)
    monkeypatch.setattr(th, "load", weights_only_load)
    return torch_loads


@pytest.mark.parametrize("kind", KINDS)
def test_loads_with_identical_predictions(kind, tmp_path, no_code_from_files):
    model = make_model(kind)
    model.learn(5)
    model.save(tmp_path / "model.zip")
    loaded = type(model).load(tmp_path / "model.zip")
    assert no_code_from_files, "the tensors should have been read with torch.load(weights_only=True)"
    observations = model.dataset.observations[:8]
    preferences = np.random.default_rng(0).dirichlet(np.ones(2), size=8)
    assert_same_predictions(model, loaded, observations, preferences)
    if getattr(model, "bc_weights", None) is None:  # the baselines have no w_bc table at all
        assert getattr(loaded, "bc_weights", None) is None
    else:
        np.testing.assert_array_equal(loaded.bc_weights.preferences, model.bc_weights.preferences)
        np.testing.assert_array_equal(loaded.bc_weights.weights, model.bc_weights.weights)
        assert loaded.bc_weights.metadata == {"method": "test"}
    assert loaded.observation_space == model.observation_space and loaded.action_space == model.action_space
    assert loaded.lr_schedule(1.0) == model.lr_schedule(1.0)


@pytest.mark.parametrize("kind", ["MSEPolicy", "DiffusionPolicy", "MOCQL"])
def test_policy_file_round_trips(kind, tmp_path, monkeypatch):
    monkeypatch.setattr(f"{CLOUDPICKLE}.loads", lambda *args, **kwargs: pytest.fail("cloudpickle.loads called"))
    policy = make_model(kind).policy
    policy.save(tmp_path / "policy.pt")
    loaded = load_policy(type(policy), tmp_path / "policy.pt", device="cpu")
    assert type(loaded) is type(policy)
    assert loaded.state_dict().keys() == policy.state_dict().keys()
    for name, tensor in policy.state_dict().items():
        assert th.equal(loaded.state_dict()[name], tensor), name
