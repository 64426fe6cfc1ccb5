"""Whether a model acts within its data's preferences, chosen from a few trajectories at deployment.

Trained with theta 0, PRMORL's networks see only the data's behaviour preferences; beyond their range a model
either acts at the preference given (the networks extrapolate) or at the nearest preference inside the range
(``act_within_data_preferences``). Which of the two serves the preferences better depends on the data: on the
stored learning-curve models (``benchmarks/acting_range.py``, 3 seeds), acting within raised the EU of the MSE and
CVAE policies on HalfCheetah amateur and lowered it (and the Hv by 4 to 8%) on Swimmer amateur, while the Diffusion
policy gained on both. So, as
Algorithm 2 tunes ``w_bc`` from rollouts, :func:`choose_acting_range` tunes this switch: it runs the target
preferences that lie beyond the range in both modes, on the same resets, and keeps the mode whose mean utility
``w . R`` is higher.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

from sb3_prmorl.adaptation import AdaptationRollouts
from sb3_prmorl.bc_weights import resolve_bc_weights
from sb3_prmorl.preferences import check_preferences, clip_preferences, evaluation_preferences
from sb3_prmorl.rollout import ACTING_RANGE_STREAM, episode_seeds, resolve_env, rollout_preferences


@dataclass(frozen=True)
class ActingRangeChoice:
    """
    The outcome of :func:`choose_acting_range`.

    :param within_data: the chosen ``act_within_data_preferences``
    :param n_beyond: target preferences beyond the data's range (those the switch changes)
    :param n_trajectories: trajectories per such preference and mode
    :param utility_as_given: mean utility over them, acting at the preference given (``None``: none beyond)
    :param utility_within: the same, acting at the nearest preference inside the range
    """

    within_data: bool
    n_beyond: int
    n_trajectories: int
    utility_as_given: float | None
    utility_within: float | None

    def as_dict(self) -> dict[str, Any]:
        """The fields, JSON-compatible."""
        return asdict(self)


def beyond_data_range(preferences: np.ndarray, data_preference_range: list[list[float]]) -> np.ndarray:
    """
    Whether each preference lies outside the per-objective range of the data's behaviour preferences (where
    acting within the range moves it).

    :param preferences: simplex rows, shape ``(n, n_objectives)``
    :param data_preference_range: ``[low, high]``, one bound per objective each (``model.data_preference_range``)
    :return: shape ``(n,)``, bool
    """
    low, high = (th.as_tensor(bound, dtype=th.float64) for bound in data_preference_range)
    prefs = th.as_tensor(preferences, dtype=th.float64)
    moved = clip_preferences(prefs, low, high)
    return (moved - prefs).abs().amax(dim=1).numpy() > 1e-6


def choose_acting_range(
    model: Any,
    env: str | gym.Env | Any | None = None,
    preferences: np.ndarray | list[float] | None = None,
    n_trajectories: int = 10,
    seed: int = 0,
    **rollout_options: Any,
) -> ActingRangeChoice:
    """
    Set ``model.act_within_data_preferences`` to the mode that serves the target preferences beyond the data's
    range better, judged by the mean utility ``w . R`` of ``n_trajectories`` episodes per such preference in each
    mode (the same reset seeds for both), each acting with its ``w_bc`` (the adapted table, else the default). A
    tie keeps the preference given (the paper's acting). With no target preference beyond the range there is
    nothing to choose, and the model is left as it is.

    Run it after :meth:`~sb3_prmorl.PRMORL.adapt_weight`, so the modes are compared at the weights the model will
    act with. It costs ``2 * n_trajectories`` episodes per preference beyond the range.

    :param model: a PRMORL model (anything with ``act_within_data_preferences``, ``data_preference_range`` and
        PRMORL's ``predict_batch``)
    :param env: an env id or env (see :func:`~sb3_prmorl.rollout.resolve_env`); ``None`` uses ``model.env_id``
    :param preferences: the target preferences; ``None`` is the evaluation grid (101 for 2 objectives)
    :param n_trajectories: episodes per preference beyond the range and mode (>= 1)
    :param seed: seed of the episode resets
    :param rollout_options: fields of :class:`~sb3_prmorl.adaptation.AdaptationRollouts` (``max_steps``,
        ``env_kwargs``, ``backend``, ...), as adaptation takes them
    :return: the choice and the utilities it rests on
    :raises ValueError: for a model without a recorded data range, or ``n_trajectories < 1``
    """
    if n_trajectories < 1:
        raise ValueError(f"n_trajectories must be >= 1, got {n_trajectories}")
    data_range = getattr(model, "data_preference_range", None)
    if data_range is None:
        raise ValueError("the model has no data_preference_range (it is recorded when it is built from a dataset)")
    n_objectives = int(model.n_objectives)
    grid = evaluation_preferences(n_objectives) if preferences is None else preferences
    prefs = check_preferences(grid, n_objectives)
    beyond = prefs[beyond_data_range(prefs, data_range)]
    if len(beyond) == 0:
        current = bool(model.act_within_data_preferences)
        return ActingRangeChoice(current, 0, n_trajectories, None, None)
    env_id, made_kwargs = resolve_env(env, model)
    options = AdaptationRollouts(**rollout_options).options(made_kwargs)
    rows = np.repeat(beyond, n_trajectories, axis=0)
    weights = np.repeat(resolve_bc_weights(model, beyond, None), n_trajectories)
    seeds = episode_seeds(seed, len(beyond), n_trajectories, ACTING_RANGE_STREAM).reshape(-1)
    utilities = {}
    before = model.act_within_data_preferences
    try:
        for within in (False, True):
            model.act_within_data_preferences = within
            returns = rollout_preferences(model, env_id, rows, weights, seeds, **options).returns
            utilities[within] = float((returns * rows).sum(axis=1).mean())
    except BaseException:
        model.act_within_data_preferences = before  # a failed rollout leaves the model as it was
        raise
    choice = utilities[True] > utilities[False]
    model.act_within_data_preferences = choice
    return ActingRangeChoice(choice, len(beyond), n_trajectories, utilities[False], utilities[True])
