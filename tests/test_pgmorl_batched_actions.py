"""PGMORL policies: the batched deterministic action is each row's own policy, by the README's formula."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch as th

from sb3_prmorl.data.pgmorl import load_pgmorl_policies
from tests._data_helpers import write_running_mean_std_pickle

OBS_DIM, ACT_DIM, HIDDEN = 5, 3, 64


def _write_policy_folder(folder: Path, n_policies: int, seed: int = 0) -> list[dict]:
    generator = th.Generator().manual_seed(seed)
    rng = np.random.default_rng(seed)
    folder.mkdir()
    policies = []
    for i in range(n_policies):
        state = {
            "base.actor.0.weight": th.randn(HIDDEN, OBS_DIM, generator=generator, dtype=th.float64),
            "base.actor.0.bias": th.randn(HIDDEN, generator=generator, dtype=th.float64),
            "base.actor.2.weight": th.randn(HIDDEN, HIDDEN, generator=generator, dtype=th.float64) / 8,
            "base.actor.2.bias": th.randn(HIDDEN, generator=generator, dtype=th.float64),
            "dist.fc_mean.weight": th.randn(ACT_DIM, HIDDEN, generator=generator, dtype=th.float64),
            "dist.fc_mean.bias": th.randn(ACT_DIM, generator=generator, dtype=th.float64) / 4,
            "dist.logstd._bias": th.zeros(ACT_DIM, 1, dtype=th.float64),
        }
        th.save(state, folder / f"EP_policy_{i}.pt")
        mean, var = rng.normal(size=OBS_DIM), rng.uniform(0.5, 2.0, size=OBS_DIM)
        write_running_mean_std_pickle(
            folder / f"EP_env_params_{i}.pkl",
            {"ob_rms": (mean, var, 100.0), "ret_rms": (np.zeros(()), np.ones(()), 1.0)},
        )
        policies.append({"state": state, "mean": mean, "var": var})
    np.savetxt(folder / "objs.txt", rng.uniform(1, 10, size=(n_policies, 2)), delimiter=",", fmt="%.6f")
    return policies


def _reference_action(policy: dict, obs: np.ndarray) -> np.ndarray:
    s = {k: v.numpy() for k, v in policy["state"].items()}
    x = np.clip((obs - policy["mean"]) / np.sqrt(policy["var"] + 1e-8), -10, 10)
    h = np.tanh(s["base.actor.0.weight"] @ x + s["base.actor.0.bias"])
    h = np.tanh(s["base.actor.2.weight"] @ h + s["base.actor.2.bias"])
    return np.clip(s["dist.fc_mean.weight"] @ h + s["dist.fc_mean.bias"], -1, 1)


def test_each_row_uses_its_own_policy(tmp_path):
    policies = _write_policy_folder(tmp_path / "pgmorl", n_policies=4)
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
    _write_policy_folder(tmp_path / "pgmorl", n_policies=4)
    policy_set = load_pgmorl_policies(tmp_path / "pgmorl")
    normalised = policy_set.normalised_objectives()
    np.testing.assert_allclose(normalised.sum(axis=1), 1.0)
    assert policy_set.nearest_policy(normalised[[2, 0]] + 1e-9).tolist() == [2, 0]


def test_missing_folder_says_what_is_missing(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"objs.txt is missing.*EP_policy_\{i\}.pt.*PEDA"):
        load_pgmorl_policies(tmp_path / "nowhere")
    _write_policy_folder(tmp_path / "pgmorl", n_policies=3)
    (tmp_path / "pgmorl" / "EP_env_params_1.pkl").unlink()
    with pytest.raises(FileNotFoundError, match=r"lists 3 policies but EP_env_params_1.pkl"):
        load_pgmorl_policies(tmp_path / "pgmorl")
