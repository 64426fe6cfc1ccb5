"""
Settings chosen from the data: what kind of data a dataset is, and the PrefID threshold and behaviour-cloning
scale that suit it.

Two kinds of offline multi-objective data need different settings. D4MORL-style data come from many behaviour
policies spread along a front: PRMORL trains each transition at its trajectory's behaviour preference (theta 0)
with the paper's D4MORL eta. Single-preference data (D4RL/MOSB style: one agent trained on one scalar reward,
medium or medium-replay) hold one trade-off only: a policy trained at that preference cannot follow any other, so
PRMORL trains at every preference (theta 1) with a light eta that lets the critic move it along the front.

The kind is read off the approximate behaviour preferences of the data's best trajectories: single-preference
data have nearly one direction of return there, D4MORL data a whole range. Falls (Hopper, Walker2d) and the early
episodes of a replay buffer scatter the preferences of the short, poor trajectories, which is why only the
trajectories within :data:`TOP_RETURN_FRACTION` of the best return sum count.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from sb3_prmorl.preferences import behaviour_preferences

#: Trajectories whose (shifted) return sum is at least this fraction of the largest count for the spread.
TOP_RETURN_FRACTION = 0.75
#: Below this spread of behaviour preferences the data are single-preference. Measured on the ten datasets of the
#: benchmark tables: single-preference MOSB medium sets 0.011 to 0.035, D4MORL sets 0.089 (the narrow band) to 0.78.
#: It misreads three single-agent sets made since as multi-preference: MOSB Hopper medium-replay (0.186: only 3 of
#: its 563 trajectories count, one an outlier), MOSB Walker2d medium-replay (0.278: 6 of 438 count, one an
#: outlier) and the three-objective Hopper medium (0.084). On the Hopper medium-replay data the misread settings do
#: far better than the single-preference ones (MSE, 3 seeds, 5k steps: 1.41 D against 0.10 D;
#: docs/benchmarks/mosb.md).
SINGLE_PREFERENCE_SPREAD = 0.05
#: The percentiles whose distance is the spread (robust to a few odd trajectories).
SPREAD_PERCENTILES = (5.0, 95.0)
#: PrefID threshold on single-preference data: every preference (the paper's MOSB setting).
SINGLE_PREFERENCE_THETA = 1.0
#: PrefID threshold on multi-preference data: each transition at its behaviour preference.
MULTI_PREFERENCE_THETA = 0.0

DataKind = Literal["single-preference", "multi-preference"]


def behaviour_preference_spread(returns: np.ndarray, top_fraction: float = TOP_RETURN_FRACTION) -> float:
    """
    How widely the behaviour preferences of the data's best trajectories spread: the largest, over objectives, of
    the distance between the 5th and 95th percentiles of ``R(tau) / ||R(tau)||_1`` among the trajectories whose
    return sum (objectives with negative returns shifted, as :func:`~sb3_prmorl.preferences.behaviour_preferences`
    does) is at least ``top_fraction`` of the largest.

    :param returns: undiscounted vector returns, shape ``(n_trajectories, n_objectives)``
    :param top_fraction: the share of the best return sum a trajectory needs to count, in ``[0, 1]``
    :return: the spread, in ``[0, 1]``
    """
    if not 0.0 <= top_fraction <= 1.0:
        raise ValueError(f"top_fraction must lie in [0, 1], got {top_fraction}")
    preferences = behaviour_preferences(returns)
    returns = np.asarray(returns, dtype=np.float64)
    totals = (returns - np.minimum(returns.min(axis=0), 0.0)).sum(axis=1)
    best = preferences[totals >= top_fraction * totals.max()]
    low, high = np.percentile(best, SPREAD_PERCENTILES, axis=0)
    return float((high - low).max())


@dataclass(frozen=True)
class SettingsFromData:
    """
    The settings chosen for a dataset, and why.

    :param kind: ``"single-preference"`` or ``"multi-preference"``
    :param spread: the data's :func:`behaviour_preference_spread`
    :param theta: the PrefID threshold chosen
    :param bc_scale: the behaviour-cloning scale eta chosen
    :param actor_kwargs: keyword arguments of the actor chosen (the CVAE's latent clip on single-preference data)
    :param chosen: the names of the settings that were left to the data (the others were given explicitly)
    :param lambda_from: what the Q term's normaliser lambda is taken from (``PRMORL(lambda_from=...)``)
    """

    kind: DataKind
    spread: float
    theta: float
    bc_scale: float
    actor_kwargs: dict[str, Any]
    chosen: tuple[str, ...]
    lambda_from: str = "critic"

    def summary(self) -> str:
        """One line for the log: the kind, the evidence and what was set from it."""
        values = {"theta": self.theta, "bc_scale": self.bc_scale, "lambda_from": self.lambda_from, **self.actor_kwargs}
        settings = ", ".join(f"{name}={values[name]}" for name in self.chosen)
        return (
            f"{self.kind} data (behaviour-preference spread {self.spread:.3f}, threshold "
            f"{SINGLE_PREFERENCE_SPREAD:g}): {settings or 'nothing left to choose'}"
        )

    def to_dict(self) -> dict[str, Any]:
        """The choice as plain JSON-able values (kept in saved models)."""
        return {**asdict(self), "chosen": list(self.chosen)}


def data_kind(returns: np.ndarray, threshold: float = SINGLE_PREFERENCE_SPREAD) -> tuple[DataKind, float]:
    """
    The kind of a dataset, from its trajectories' returns.

    :param returns: undiscounted vector returns, shape ``(n_trajectories, n_objectives)``
    :param threshold: spreads below it are single-preference data
    :return: the kind and the spread it was read from
    """
    spread = behaviour_preference_spread(returns)
    return ("single-preference" if spread < threshold else "multi-preference"), spread


def choose_settings(
    returns: np.ndarray,
    multi_preference_bc_scale: float,
    single_preference_bc_scale: float,
    single_preference_actor_kwargs: dict[str, Any] | None = None,
    theta: float | None = None,
    bc_scale: float | None = None,
    actor_kwargs: dict[str, Any] | None = None,
    single_preference_lambda_from: str = "critic",
    lambda_from: str | None = None,
) -> SettingsFromData:
    """
    Choose theta, eta, the actor's settings and lambda's source for a dataset, keeping those given explicitly.

    :param returns: the dataset's trajectory returns, shape ``(n_trajectories, n_objectives)``
    :param multi_preference_bc_scale: the regulariser's eta on multi-preference data (the paper's D4MORL value)
    :param single_preference_bc_scale: the regulariser's eta on single-preference data
    :param single_preference_actor_kwargs: the regulariser's actor settings on single-preference data
    :param theta: an explicit theta (kept), or ``None`` to choose it
    :param bc_scale: an explicit eta (kept), or ``None`` to choose it
    :param actor_kwargs: the actor settings given explicitly (kept); the others are chosen only with eta
    :param single_preference_lambda_from: the regulariser's source of lambda on single-preference data
    :param lambda_from: an explicit source of lambda (kept), or ``None`` to choose it: with eta, as eta's scale
        depends on it (an explicit eta keeps the paper's ``"critic"``)
    :return: the choice
    """
    kind, spread = data_kind(returns)
    single = kind == "single-preference"
    chosen_theta = SINGLE_PREFERENCE_THETA if single else MULTI_PREFERENCE_THETA
    chosen_scale = single_preference_bc_scale if single else multi_preference_bc_scale
    # The actor settings go with eta (the CVAE's latent clip matters at a small eta): an explicit eta keeps the
    # actor as given.
    given = actor_kwargs or {}
    chosen_actor_kwargs = {
        name: value
        for name, value in (single_preference_actor_kwargs or {}).items()
        if single and bc_scale is None and name not in given
    }
    chosen_lambda = single_preference_lambda_from if single and bc_scale is None else "critic"
    chosen = (
        *(["theta"] if theta is None else []),
        *(["bc_scale"] if bc_scale is None else []),
        *(["lambda_from"] if lambda_from is None else []),
        *chosen_actor_kwargs,
    )
    return SettingsFromData(
        kind=kind,
        spread=spread,
        theta=chosen_theta if theta is None else float(theta),
        bc_scale=chosen_scale if bc_scale is None else float(bc_scale),
        actor_kwargs=chosen_actor_kwargs,
        chosen=tuple(chosen),
        lambda_from=chosen_lambda if lambda_from is None else lambda_from,
    )


def choose_policy_settings(
    policy_class: type,
    returns: np.ndarray,
    theta: float | None = None,
    bc_scale: float | None = None,
    actor_kwargs: dict[str, Any] | None = None,
    lambda_from: str | None = None,
) -> SettingsFromData:
    """
    :func:`choose_settings` with a regulariser's own values for each kind of data: what ``PRMORL(policy, ...)``
    chooses for data of these returns.

    :param policy_class: a :class:`~sb3_prmorl.policies.PRMORLPolicy` subclass (its ``default_bc_scale``,
        ``single_preference_bc_scale``, ``single_preference_actor_kwargs`` and ``single_preference_lambda_from``)
    :param returns: the dataset's trajectory returns, shape ``(n_trajectories, n_objectives)``
    :param theta: as :func:`choose_settings`
    :param bc_scale: as :func:`choose_settings`
    :param actor_kwargs: as :func:`choose_settings`
    :param lambda_from: as :func:`choose_settings`
    """
    return choose_settings(
        returns,
        multi_preference_bc_scale=policy_class.default_bc_scale,
        single_preference_bc_scale=policy_class.single_preference_bc_scale,
        single_preference_actor_kwargs=policy_class.single_preference_actor_kwargs,
        theta=theta,
        bc_scale=bc_scale,
        actor_kwargs=actor_kwargs,
        single_preference_lambda_from=policy_class.single_preference_lambda_from,
        lambda_from=lambda_from,
    )
