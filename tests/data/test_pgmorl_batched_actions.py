"""PGMORL policies: the batched deterministic action is each row's own policy, by the README's formula."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_prmorl.data.pgmorl import load_pgmorl_policies
from tests._data_helpers import write_policy_folder

OBS_DIM, ACT_DIM = 5, 3


def _reference_action(policy: dict, obs: np.ndarray) -> np.ndarray:
    s = {k: v.numpy() for k, v in policy["state"].items()}
    x = np.clip((obs - policy["mean"]) / np.sqrt(policy["var"] + 1e-8), -10, 10)
    h = np.tanh(s["base.actor.0.weight"] @ x + s["base.actor.0.bias"])
    h = np.tanh(s["base.actor.2.weight"] @ h + s["base.actor.2.bias"])
    return np.clip(s["dist.fc_mean.weight"] @ h + s["dist.fc_mean.bias"], -1, 1)


def test_each_row_uses_its_own_policy(tmp_path):
    policies = write_policy_folder(tmp_path / "pgmorl", 4, OBS_DIM, ACT_DIM)
    policy_set = load_pgmorl_policies(tmp_path / "pgmorl")
    assert (policy_set.n_policies, policy_set.obs_dim, policy_set.act_dim) == (4, OBS_DIM, ACT_DIM)
    rng = np.random.default_rng(1)
    observations = rng.normal(scale=3.0, size=(9, OBS_DIM))
    indices = np.array([3, 0, 1, 1, 2, 3, 0, 2, 2])
    actions = policy_set.act(observations, indices)
    expected = np.stack([_reference_action(policies[i], o) for i, o in zip(indices, observations, strict=True)])
    np.testing.assert_allclose(actions, expected, rtol=1e-12, atol=1e-12)
    assert np.any(np.abs(actions) == 1.0)  # the clip is exercised


def test_nearest_policy_is_pedas_choice(tmp_path):
    write_policy_folder(tmp_path / "pgmorl", 4, OBS_DIM, ACT_DIM)
    policy_set = load_pgmorl_policies(tmp_path / "pgmorl")
    normalised = policy_set.normalised_objectives()
    np.testing.assert_allclose(normalised.sum(axis=1), 1.0)
    assert policy_set.nearest_policy(normalised[[2, 0]] + 1e-9).tolist() == [2, 0]


def test_missing_folder_says_what_is_missing(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"objs.txt is missing.*EP_policy_\{i\}.pt.*PEDA"):
        load_pgmorl_policies(tmp_path / "nowhere")
    write_policy_folder(tmp_path / "pgmorl", 3, OBS_DIM, ACT_DIM)
    (tmp_path / "pgmorl" / "EP_env_params_1.pkl").unlink()
    with pytest.raises(FileNotFoundError, match=r"lists 3 policies but EP_env_params_1.pkl"):
        load_pgmorl_policies(tmp_path / "pgmorl")
