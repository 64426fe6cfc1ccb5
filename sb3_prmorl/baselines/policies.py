"""Policies of the baselines: preference-conditioned behaviour cloning, RvS and a CQL actor-critic.

They share :class:`~sb3_prmorl.policies.OfflineMOPolicy` with PRMORL's policies (dataset state statistics,
action rescaling, save/load of the constructor) and reuse PRMORL's networks (:func:`~sb3_prmorl.policies.mlp`,
:class:`~sb3_prmorl.policies.MSEActor`, :class:`~sb3_prmorl.policies.VectorCritic`), but condition on
``[state, w]``: the baselines have no behaviour-cloning weight ``w_bc``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.type_aliases import Schedule
from torch import nn
from torch.nn import functional as F

from sb3_prmorl.policies import OBS_STD_EPS, MSEActor, OfflineMOPolicy, mlp

#: Bounds of the Gaussian actor's log standard deviation (SAC's).
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0


class BCPolicy(OfflineMOPolicy):
    """
    Preference-conditioned behaviour cloning: a deterministic MLP (ReLU, tanh output) on ``[state, w]`` plus
    ``extra_condition_dim`` further inputs. ``n_critics`` and ``critic_arch`` are accepted for a uniform
    constructor and unused: there is no critic.

    ``actor_kwargs`` go to :class:`~sb3_prmorl.policies.MSEActor` (``net_arch``, default 3 x 400).
    """

    actor_class = MSEActor
    #: Actor keyword arguments that ``actor_kwargs`` override.
    default_actor_kwargs: ClassVar[dict[str, Any]] = {}

    @property
    def extra_condition_dim(self) -> int:
        """Inputs beyond ``[state, w]`` (0 for BC(P))."""
        return 0

    @property
    def condition_dim(self) -> int:
        """Size of the actor's input."""
        return self.obs_dim + self.n_objectives + self.extra_condition_dim

    def _build(self, lr_schedule: Schedule) -> None:
        actor_kwargs = {**self.default_actor_kwargs, **self.actor_kwargs}
        self.actor = self.actor_class(self.condition_dim, self.action_dim, **actor_kwargs)
        self.actor.optimizer = self.optimizer_class(self.actor.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)


class MORvSPolicy(BCPolicy):
    """
    MORvS(P)'s policy: behaviour cloning on ``[state, w, g]``, ``g`` the future return of each objective per
    step left (z-scored with dataset statistics). It also holds the per-objective linear model
    ``g_target(w) = coefficients.T @ w`` that gives the conditioning target at deployment, so that a saved model
    acts without its dataset. The actor defaults to RvS's 2 x 1024 hidden layers.
    """

    default_actor_kwargs: ClassVar[dict[str, Any]] = {"net_arch": (1024, 1024)}

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.register_buffer("return_mean", th.zeros(self.n_objectives))
        self.register_buffer("return_std", th.ones(self.n_objectives))
        self.register_buffer("target_coefficients", th.zeros(self.n_objectives, self.n_objectives))

    @property
    def extra_condition_dim(self) -> int:
        """One return-per-step input per objective."""
        return self.n_objectives

    def set_return_statistics(self, mean: np.ndarray, std: np.ndarray) -> None:
        """
        Store the statistics of the per-step future returns; the actor sees ``(g - mean) / (std + 1e-3)``.

        :param mean: per-objective mean, shape ``(n_objectives,)``
        :param std: per-objective standard deviation, shape ``(n_objectives,)``
        """
        self.return_mean.copy_(th.as_tensor(np.asarray(mean).reshape(-1), dtype=th.float32))
        self.return_std.copy_(th.as_tensor(np.asarray(std).reshape(-1), dtype=th.float32) + OBS_STD_EPS)

    def normalize_return(self, returns: th.Tensor) -> th.Tensor:
        """Z-score per-step future returns with the stored statistics."""
        return (returns - self.return_mean) / self.return_std

    def set_target_coefficients(self, coefficients: np.ndarray) -> None:
        """
        Store the linear target model: ``g_target(w) = w @ coefficients``.

        :param coefficients: shape ``(n_objectives, n_objectives)``, column ``i`` for objective ``i``
        """
        self.target_coefficients.copy_(th.as_tensor(np.asarray(coefficients), dtype=th.float32))

    def target_returns(self, preferences: th.Tensor) -> th.Tensor:
        """
        The per-step return targets of the linear model for each preference.

        :param preferences: simplex rows, shape ``(batch, n_objectives)``
        :return: shape ``(batch, n_objectives)``
        """
        return preferences @ self.target_coefficients

    def conditions(self, observations: th.Tensor, preferences: th.Tensor, returns: th.Tensor) -> th.Tensor:
        """
        The actor's input ``[state, w, g]``.

        :param observations: normalised states
        :param preferences: preferences ``w``
        :param returns: raw per-step future returns ``g`` (normalised here)
        """
        return th.cat((observations, preferences, self.normalize_return(returns)), dim=1)


class TanhGaussianActor(nn.Module):
    """
    SAC's squashed Gaussian actor: an MLP gives the mean and log standard deviation of ``u``, the action is
    ``tanh(u)``.

    :param condition_dim: size of ``[state, w]``
    :param action_dim: action size
    :param net_arch: hidden widths (ReLU)
    """

    def __init__(self, condition_dim: int, action_dim: int, net_arch: Sequence[int] = (400,) * 3) -> None:
        super().__init__()
        self.net = mlp(condition_dim, 2 * action_dim, net_arch, nn.ReLU)

    def _distribution(self, condition: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        mean, log_std = self.net(condition).chunk(2, dim=-1)
        return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def sample(self, condition: th.Tensor, deterministic: bool = False) -> th.Tensor:
        """An action per row: ``tanh(mean)`` when ``deterministic``, else a squashed Gaussian draw."""
        if deterministic:
            return th.tanh(self._distribution(condition)[0])
        return self.sample_with_log_prob(condition)[0]

    def sample_with_log_prob(self, condition: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """
        A reparameterised action per row and its log density (with the tanh correction).

        :param condition: ``[state, w]``, shape ``(batch, condition_dim)``; any leading dimensions work
        :return: actions ``(..., action_dim)`` and log densities ``(...)``
        """
        mean, log_std = self._distribution(condition)
        noise = th.randn_like(mean)
        pre_tanh = mean + log_std.exp() * noise
        gaussian_log_prob = (-0.5 * noise.pow(2) - log_std - 0.5 * math.log(2.0 * math.pi)).sum(dim=-1)
        # log(1 - tanh(u)^2) in a form that stays finite for large |u|.
        correction = (2.0 * (math.log(2.0) - pre_tanh - F.softplus(-2.0 * pre_tanh))).sum(dim=-1)
        return th.tanh(pre_tanh), gaussian_log_prob - correction


class MOCQLPolicy(OfflineMOPolicy):
    """
    MO-CQL's policy: a preference-conditioned squashed Gaussian actor on ``[state, w]`` and a vector critic
    ensemble on ``[state, w, action]`` with its target. ``actor_kwargs`` go to :class:`TanhGaussianActor`.
    """

    actor_class = TanhGaussianActor

    def _build(self, lr_schedule: Schedule) -> None:
        condition_dim = self.obs_dim + self.n_objectives
        critic_dim = condition_dim + self.action_dim
        self.actor = self.actor_class(condition_dim, self.action_dim, **self.actor_kwargs)
        self._build_critic(critic_dim, lr_schedule)
        self.actor.optimizer = self.optimizer_class(self.actor.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)
