"""PGMORL's Pareto-set policies (the behaviour policies of D4MORL), evaluated many at once.

A policy folder holds, for each policy ``i``, ``EP_policy_{i}.pt`` (a float64 torch state dict),
``EP_env_params_{i}.pkl`` (its observation statistics, read through the restricted unpickler) and one row of
``objs.txt`` (PGMORL's objective vector of that policy). The deterministic action is::

    x = clip((obs - ob_rms.mean) / sqrt(ob_rms.var + 1e-8), -10, 10)
    a = clip(fc_mean(tanh(actor2(tanh(actor0(x))))), -1, 1)

The folders are not part of this package: they come with PEDA's repository (``data_generation``), and every
function here takes the folder as an argument.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch as th

from sb3_prmorl.safe_pickle import PGMORL_GLOBALS, load_pickle

__all__ = ["PGMORLPolicySet", "load_pgmorl_policies"]

_LAYERS = {
    "actor0": ("base.actor.0.weight", "base.actor.0.bias"),
    "actor2": ("base.actor.2.weight", "base.actor.2.bias"),
    "fc_mean": ("dist.fc_mean.weight", "dist.fc_mean.bias"),
}
_OBS_EPSILON = 1e-8
_OBS_CLIP = 10.0


@dataclass
class PGMORLPolicySet:
    """
    A stack of PGMORL policies with the same architecture.

    :param weights: per layer name (``actor0``, ``actor2``, ``fc_mean``) the stacked weight
        ``(n_policies, out, in)`` and bias ``(n_policies, out)``, float64
    :param obs_mean: observation mean of each policy, shape ``(n_policies, obs_dim)``
    :param obs_var: observation variance of each policy, shape ``(n_policies, obs_dim)``
    :param objectives: PGMORL's objective vector of each policy (``objs.txt``), shape ``(n_policies, n_obj)``
    :param folder: where they were read from
    """

    weights: dict[str, tuple[np.ndarray, np.ndarray]]
    obs_mean: np.ndarray
    obs_var: np.ndarray
    objectives: np.ndarray
    folder: Path

    @property
    def n_policies(self) -> int:
        """Number of policies."""
        return int(self.objectives.shape[0])

    @property
    def obs_dim(self) -> int:
        """Observation size."""
        return int(self.obs_mean.shape[1])

    @property
    def act_dim(self) -> int:
        """Action size."""
        return int(self.weights["fc_mean"][0].shape[1])

    @property
    def n_objectives(self) -> int:
        """Number of objectives."""
        return int(self.objectives.shape[1])

    def normalised_objectives(self) -> np.ndarray:
        """``objs / objs.sum(axis=1)``: the preference each policy stands for, as PEDA computes it."""
        return self.objectives / self.objectives.sum(axis=1, keepdims=True)

    def nearest_policy(self, preferences: np.ndarray) -> np.ndarray:
        """
        The policy of each preference: ``argmin_i sum((objs_n[i] - w) ** 2)`` (PEDA's choice).

        :param preferences: shape ``(n, n_objectives)``
        :return: policy indices, shape ``(n,)``, int64
        """
        preferences = np.asarray(preferences, dtype=np.float64)
        distances = np.sum((self.normalised_objectives()[None] - preferences[:, None]) ** 2, axis=2)
        return np.argmin(distances, axis=1).astype(np.int64)

    def act(self, observations: np.ndarray, policy_indices: np.ndarray) -> np.ndarray:
        """
        The deterministic action of policy ``policy_indices[k]`` at ``observations[k]``, for every row at once.

        :param observations: shape ``(m, obs_dim)``
        :param policy_indices: shape ``(m,)``, each in ``[0, n_policies)``
        :return: actions in [-1, 1], shape ``(m, act_dim)``, float64
        """
        index = np.asarray(policy_indices, dtype=np.int64)
        x = np.asarray(observations, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.obs_dim or index.shape != (x.shape[0],):
            raise ValueError(
                f"observations must have shape (m, {self.obs_dim}) and policy_indices (m,), "
                f"got {x.shape} and {index.shape}"
            )
        x = np.clip((x - self.obs_mean[index]) / np.sqrt(self.obs_var[index] + _OBS_EPSILON), -_OBS_CLIP, _OBS_CLIP)
        for name in ("actor0", "actor2", "fc_mean"):
            weight, bias = self.weights[name]
            # One matrix-vector product per row with that row's policy. numpy's einsum, single-threaded, beats
            # torch.bmm at these sizes, most of all on a shared machine where torch's thread pool stalls.
            x = np.einsum("moi,mi->mo", weight[index], x) + bias[index]
            if name != "fc_mean":
                x = np.tanh(x)
        return np.clip(x, -1.0, 1.0)


def load_pgmorl_policies(folder: str | os.PathLike[str]) -> PGMORLPolicySet:
    """
    Read every policy of a PGMORL folder (one per row of ``objs.txt``).

    :param folder: e.g. ``.../HalfCheetah-v2`` holding ``objs.txt``, ``EP_policy_{i}.pt`` and
        ``EP_env_params_{i}.pkl``
    :raises FileNotFoundError: saying which files are missing and where they come from
    """
    folder = Path(folder)
    expected = "objs.txt, EP_policy_{i}.pt and EP_env_params_{i}.pkl for each policy i (PGMORL's Pareto set)"
    objs_file = folder / "objs.txt"
    if not objs_file.is_file():
        raise FileNotFoundError(
            f"{objs_file} is missing: a PGMORL policy folder must hold {expected}. The D4MORL behaviour policies "
            f"come with PEDA's repository (github.com/baitingzbt/PEDA, data_generation); pass its folder."
        )
    objectives = np.loadtxt(objs_file, delimiter=",", ndmin=2)
    if objectives.shape[0] == 0 or not np.all(np.isfinite(objectives)):
        raise ValueError(f"{objs_file}: expected one finite comma-separated row per policy, got {objectives.shape}")
    n_policies = objectives.shape[0]
    missing = [
        name
        for i in range(n_policies)
        for name in (f"EP_policy_{i}.pt", f"EP_env_params_{i}.pkl")
        if not (folder / name).is_file()
    ]
    if missing:
        shown = ", ".join(missing[:4]) + (f" and {len(missing) - 4} more" if len(missing) > 4 else "")
        raise FileNotFoundError(f"{folder}: objs.txt lists {n_policies} policies but {shown} are missing")

    layers: dict[str, tuple[list[th.Tensor], list[th.Tensor]]] = {name: ([], []) for name in _LAYERS}
    means, variances = [], []
    for i in range(n_policies):
        path = folder / f"EP_policy_{i}.pt"
        state = th.load(path, weights_only=True, map_location="cpu")
        for name, (weight_key, bias_key) in _LAYERS.items():
            if weight_key not in state or bias_key not in state:
                raise KeyError(f"{path}: the state dict lacks '{weight_key}' or '{bias_key}'")
            layers[name][0].append(state[weight_key].to(th.float64))
            layers[name][1].append(state[bias_key].to(th.float64))
        params_path = folder / f"EP_env_params_{i}.pkl"
        params = load_pickle(params_path, allowed=PGMORL_GLOBALS)
        if not isinstance(params, dict) or "ob_rms" not in params:
            raise KeyError(f"{params_path}: expected a dict with 'ob_rms'")
        means.append(th.as_tensor(params["ob_rms"].mean, dtype=th.float64))
        variances.append(th.as_tensor(params["ob_rms"].var, dtype=th.float64))
    try:
        weights = {name: (th.stack(w).numpy(), th.stack(b).numpy()) for name, (w, b) in layers.items()}
        obs_mean, obs_var = th.stack(means).numpy(), th.stack(variances).numpy()
    except RuntimeError as error:
        raise ValueError(f"{folder}: the policies do not all have the same shapes ({error})") from error
    return PGMORLPolicySet(weights=weights, obs_mean=obs_mean, obs_var=obs_var, objectives=objectives, folder=folder)
