"""Regularization weight adaptation (the paper's Algorithm 2): choose ``w_bc`` per target preference online.

A trained PRMORL policy acts for any augmented preference ``w_hat = ((1 - w_bc) w, w_bc)``; which ``w_bc`` gives
the best utility ``w . R`` differs between preferences (it follows how well the data cover them). Before
evaluation, a few trajectories per preference tune it: a truncated Gaussian over ``[w_bc_min, 1]`` is moved by a
score-function gradient of the expected utility, and its mean is kept. The result is a
:class:`~sb3_prmorl.bc_weights.BCWeightTable` that interpolates between the adapted preferences.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

from sb3_prmorl.bc_weights import BCWeightTable, default_bc_weight, takes_bc_weights
from sb3_prmorl.preferences import check_preferences, evaluation_preferences
from sb3_prmorl.rollout import (
    ADAPTATION_STREAM,
    MAX_BATCH_EPISODES,
    PreferencePolicy,
    episode_seeds,
    resolve_env,
    rollout_preferences,
)

# BCWeightTable is re-exported: it lived here before it had a module of its own (tests and scripts import it here).
__all__ = [
    "METHODS",
    "AdaptationRollouts",
    "BCWeightTable",
    "GradientAdaptation",
    "OracleAdaptation",
    "adapt_bc_weights",
    "adapt_gradient",
    "adapt_oracle",
    "clipped_surrogate",
    "fixed_bc_weights",
    "sample_truncated_normal",
    "truncated_normal_log_prob",
]

#: The adaptation methods of :func:`adapt_bc_weights`.
METHODS = ("gradient", "oracle", "fixed")


# --- the truncated Gaussian on [low, high] ------------------------------------------------------------------


def truncated_normal_log_prob(x: th.Tensor, mean: th.Tensor, std: th.Tensor, low: float, high: float) -> th.Tensor:
    """
    Log-density of ``N(mean, std)`` truncated to ``[low, high]``, differentiable in ``mean`` and ``std``
    (the normaliser ``Phi(beta) - Phi(alpha)`` included, so the score is that of the truncated law).

    Accurate while ``mean`` lies in ``[low, high]`` (adaptation keeps it there): then ``Phi(beta) >= 0.5`` and
    the normaliser never suffers cancellation.

    :param x: points in ``[low, high]``, broadcastable against ``mean``
    :param mean: location of the underlying normal
    :param std: its scale (> 0)
    :param low: lower truncation bound
    :param high: upper truncation bound
    :return: log-densities, the broadcast shape
    """
    alpha = (low - mean) / std
    beta = (high - mean) / std
    log_normaliser = th.log(th.special.ndtr(beta) - th.special.ndtr(alpha))
    z = (x - mean) / std
    return -0.5 * z**2 - 0.5 * math.log(2.0 * math.pi) - th.log(std) - log_normaliser


def sample_truncated_normal(
    mean: th.Tensor, std: th.Tensor, low: float, high: float, n: int, generator: th.Generator | None = None
) -> th.Tensor:
    """
    ``n`` draws per entry of ``mean`` from ``N(mean, std)`` truncated to ``[low, high]``, by the inverse CDF
    (all entries at once).

    :param mean: shape ``(P,)``
    :param std: shape ``(P,)``
    :param low: lower bound
    :param high: upper bound
    :param n: draws per entry
    :param generator: torch generator, for reproducibility
    :return: shape ``(P, n)``, within ``[low, high]``
    """
    mean = mean[:, None]
    std = std[:, None]
    cdf_low = th.special.ndtr((low - mean) / std)
    cdf_high = th.special.ndtr((high - mean) / std)
    uniform = th.rand(mean.shape[0], n, generator=generator, dtype=mean.dtype)
    draws = mean + std * th.special.ndtri(cdf_low + uniform * (cdf_high - cdf_low))
    # ndtri of a probability rounded to 0 or 1 is infinite; the clamp puts such draws on the bound.
    return draws.clamp(low, high)


# --- Algorithm 2 --------------------------------------------------------------------------------------------


def _normalised_advantages(utilities: np.ndarray, eps: float = 1e-8) -> np.ndarray:
    """Utilities minus their per-row mean (the baseline), over their per-row std: unit scale at any return size."""
    centred = utilities - utilities.mean(axis=1, keepdims=True)
    return centred / (utilities.std(axis=1, keepdims=True) + eps)


def clipped_surrogate(ratio: th.Tensor, advantages: th.Tensor, ratio_clip: float | None) -> th.Tensor:
    """
    The surrogate of each draw that Algorithm 2 ascends: ``rho A``, or with ``ratio_clip`` PPO's pessimistic
    ``min(rho A, clip(rho, 1 - ratio_clip, 1 + ratio_clip) A)``. A draw whose probability has already risen beyond
    ``1 + ratio_clip`` for a positive advantage, or fallen below ``1 - ratio_clip`` for a negative one, gains nothing
    from moving further (its gradient is zero); one that moved the other way keeps the whole ``rho A``.

    :param ratio: importance ratios ``p(w_bc) / p_old(w_bc)``
    :param advantages: advantages, broadcastable against ``ratio``
    :param ratio_clip: ``eps``, or ``None`` for no clip
    :return: the broadcast shape
    """
    surrogate = ratio * advantages
    if ratio_clip is None:
        return surrogate
    return th.minimum(surrogate, ratio.clamp(1.0 - ratio_clip, 1.0 + ratio_clip) * advantages)


# --- settings ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GradientAdaptation:
    """
    Settings of the paper's Algorithm 2 (:func:`adapt_gradient`).

    :param n_iterations: iterations N (3 in the paper)
    :param n_trajectories: trajectories K per preference and iteration (10 in the paper)
    :param learning_rate: Adam learning rate on ``(mu, log sigma)``
    :param init_mean: initial ``mu``; ``None`` is the model's default weight
    :param init_std: initial ``sigma``
    :param n_updates: Adam steps per iteration
    :param ratio_clip: clip the importance ratio to ``1 +- ratio_clip`` as PPO does; ``None`` (the default)
        leaves it unclipped, as the authors' code does
    :param std_bounds: ``sigma`` is kept within these bounds
    """

    n_iterations: int = 3
    n_trajectories: int = 10
    learning_rate: float = 0.01
    init_mean: float | None = None
    init_std: float = 0.2
    n_updates: int = 20
    ratio_clip: float | None = None
    std_bounds: tuple[float, float] = (0.01, 1.0)

    def __post_init__(self) -> None:
        if self.ratio_clip is not None and not 0.0 < self.ratio_clip < 1.0:
            raise ValueError(f"ratio_clip must lie in (0, 1) or be None, got {self.ratio_clip}")
        if self.n_iterations < 1 or self.n_trajectories < 2 or self.n_updates < 1:
            raise ValueError(
                "need n_iterations >= 1, n_trajectories >= 2 (the mean baseline needs two) and n_updates >= 1, "
                f"got {self.n_iterations}, {self.n_trajectories} and {self.n_updates}"
            )
        min_std, max_std = self.std_bounds
        if not 0.0 < min_std <= self.init_std <= max_std:
            raise ValueError(
                f"need 0 < std_bounds[0] <= init_std <= std_bounds[1], got {self.init_std} and {self.std_bounds}"
            )


@dataclass(frozen=True)
class OracleAdaptation:
    """
    Settings of the oracle (:func:`adapt_oracle`): the best of a grid of weights, each run at every preference.

    :param grid_size: number of equidistant candidate weights in ``[w_bc_min, 1]``
    :param n_episodes: episodes per preference and candidate
    """

    grid_size: int = 20
    n_episodes: int = 5

    def __post_init__(self) -> None:
        if self.grid_size < 1 or self.n_episodes < 1:
            raise ValueError(
                f"oracle_grid_size and oracle_episodes must be >= 1, got {self.grid_size} and {self.n_episodes}"
            )


@dataclass(frozen=True)
class AdaptationRollouts:
    """
    How the adaptation's episodes run (:func:`sb3_prmorl.rollout.rollout_preferences`).

    :param deterministic: act deterministically
    :param max_steps: cut episodes after this many steps (``None``: the env's own limit)
    :param env_kwargs: keyword arguments for the env
    :param backend: the rollout backend (see :func:`sb3_prmorl.rollout.run_episodes`)
    :param progress_bar: show a progress bar over each rollout's time steps
    :param max_batch_episodes: the most episodes stepped together (each MuJoCo env holds about 1 MB; the
        oracle's default 101 x 20 x 5 episodes then run in 5 batches); ``None``: all of them
    """

    deterministic: bool = True
    max_steps: int | None = None
    env_kwargs: dict[str, Any] | None = None
    backend: str = "auto"
    progress_bar: bool = False
    max_batch_episodes: int | None = MAX_BATCH_EPISODES

    def options(self, made_kwargs: dict[str, Any]) -> dict[str, Any]:
        """
        Keyword arguments of :func:`~sb3_prmorl.rollout.rollout_preferences`: these settings, with the arguments
        the env was made with under the ``env_kwargs`` given.
        """
        return {**asdict(self), "env_kwargs": {**made_kwargs, **(self.env_kwargs or {})}}


#: The flat keyword of :func:`adapt_bc_weights` for each oracle setting.
_ORACLE_KEYWORDS = {"oracle_grid_size": "grid_size", "oracle_episodes": "n_episodes"}


def _target_preferences(model: PreferencePolicy, preferences: np.ndarray | list[float] | None) -> np.ndarray:
    """The checked target preferences (``None``: the evaluation grid) of a model with a w_bc input."""
    if not takes_bc_weights(model):
        raise ValueError(f"{type(model).__name__} has no behaviour-cloning weight input to adapt")
    n_objectives = int(model.n_objectives)
    return check_preferences(evaluation_preferences(n_objectives) if preferences is None else preferences, n_objectives)


def _weight_range(model: PreferencePolicy) -> tuple[float, float]:
    """``[w_bc_min, 1]``, the weights the model was trained for."""
    low = float(model.bc_weight_min)
    if not 0.0 <= low < 1.0:
        raise ValueError(f"model.bc_weight_min must lie in [0, 1), got {low}")
    return low, 1.0


# --- the three methods -------------------------------------------------------------------------------------


def adapt_bc_weights(
    model: PreferencePolicy,
    env: str | gym.Env | Any | None,
    preferences: np.ndarray | list[float] | None = None,
    *,
    method: str = "gradient",
    seed: int = 0,
    **options: Any,
) -> BCWeightTable:
    """
    Adapt the behaviour-cloning weight ``w_bc`` to each target preference, the method chosen by name: the
    flat form of :func:`adapt_gradient` (the paper's Algorithm 2), :func:`adapt_oracle` and
    :func:`fixed_bc_weights`, which :meth:`sb3_prmorl.PRMORL.adapt_weight` and the CLI use.

    ``options`` are the fields of the chosen method's settings (:class:`GradientAdaptation`; for the oracle
    ``oracle_grid_size`` and ``oracle_episodes``; for ``"fixed"`` ``fixed_weight``) and of
    :class:`AdaptationRollouts` (unused by ``"fixed"``, which runs no episodes).

    :param model: the preference-conditioned model (a PRMORL, or anything with its ``predict_batch``)
    :param env: an env id, a Gymnasium env or an SB3 ``VecEnv`` (re-made by id with the arguments it was made
        with, see :func:`~sb3_prmorl.rollout.resolve_env`); ``None`` uses ``model.env_id``
    :param preferences: target preferences; ``None`` is the evaluation grid (101 points for 2 objectives)
    :param method: ``"gradient"``, ``"oracle"`` or ``"fixed"``
    :param seed: seed of the weight draws and of the episode resets
    :param options: the settings, by field name
    :return: the adapted weights, with the settings (and the gradient's per-iteration history) in ``metadata``
    :raises TypeError: for an option the chosen method does not have
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    rollout_names = {field.name for field in fields(AdaptationRollouts)}
    rollouts = AdaptationRollouts(**{key: options.pop(key) for key in list(options) if key in rollout_names})
    if method == "fixed":
        accepted: set[str] = {"fixed_weight"}
    elif method == "oracle":
        accepted = set(_ORACLE_KEYWORDS)
    else:
        accepted = {field.name for field in fields(GradientAdaptation)}
    unknown = sorted(set(options) - accepted)
    if unknown:
        raise TypeError(
            f"adapt_bc_weights(method={method!r}) got options it does not use: {', '.join(unknown)} "
            f"(it takes {', '.join(sorted(accepted | rollout_names))})"
        )
    if method == "fixed":
        return fixed_bc_weights(model, preferences, options.get("fixed_weight"))
    if method == "oracle":
        settings = OracleAdaptation(**{_ORACLE_KEYWORDS[key]: value for key, value in options.items()})
        return adapt_oracle(model, env, preferences, settings, rollouts, seed)
    return adapt_gradient(model, env, preferences, GradientAdaptation(**options), rollouts, seed)


def fixed_bc_weights(
    model: PreferencePolicy, preferences: np.ndarray | list[float] | None = None, weight: float | None = None
) -> BCWeightTable:
    """
    One weight at every preference, without rollouts: the baseline the adaptation is measured against.

    :param model: the preference-conditioned model
    :param preferences: target preferences; ``None`` is the evaluation grid
    :param weight: the weight; ``None`` is the model's default weight
    :return: the table
    """
    prefs = _target_preferences(model, preferences)
    _weight_range(model)  # refuses a model whose trained range is broken, as the other methods do
    value = default_bc_weight(model) if weight is None else float(weight)
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"fixed_weight must lie in [0, 1], got {value}")
    return BCWeightTable(prefs, np.full(len(prefs), value), {"method": "fixed"})


def adapt_gradient(
    model: PreferencePolicy,
    env: str | gym.Env | Any | None,
    preferences: np.ndarray | list[float] | None = None,
    settings: GradientAdaptation | None = None,
    rollouts: AdaptationRollouts | None = None,
    seed: int = 0,
) -> BCWeightTable:
    """
    Adapt the behaviour-cloning weight ``w_bc`` to each target preference by the paper's Algorithm 2.

    Per preference, a Gaussian ``N(mu, sigma)`` truncated to ``[w_bc_min, 1]`` is tuned. Each of
    ``n_iterations`` iterations draws ``n_trajectories`` weights per preference, runs every preference's
    trajectories in one batched rollout, scores each by ``w . R(tau)``, and takes ``n_updates`` Adam steps on
    ``(mu, log sigma)`` of the surrogate ``-mean[min(rho A, clip(rho) A)]``, where
    ``rho = p(w_bc) / p_old(w_bc)``, ``clip`` bounds it to ``1 +- ratio_clip`` and ``A`` is the utility minus
    its mean (the baseline) divided by its standard deviation. The first step's gradient is exactly the
    REINFORCE score-function gradient (``rho = 1``); later steps reuse the batch through the importance ratio.
    The score is that of the truncated law, the normaliser's dependence on ``(mu, sigma)`` included. The
    returned weight is ``mu``.

    Differences from the authors' code, and why: the paper says truncated Gaussian; their code samples a
    tanh-squashed Gaussian mapped onto ``[w_bc_min, 1]``. We follow the paper. Like their code we use Adam
    with learning rate 0.01 and 20 updates per iteration (one update per iteration would move ``mu`` by at most
    ``3 * 0.01``), clip ``sigma`` (their log-std clip is [-3, 0] in the pre-tanh space; here ``std_bounds`` in
    ``w_bc`` units). They start at the middle of the range (pre-tanh mean 0, ``w_bc = 0.6``); we start at the
    model's default weight (:func:`~sb3_prmorl.bc_weights.default_bc_weight`; PRMORL's is 0.5). We divide
    the advantage by its standard deviation (they do not) so the surrogate has unit scale whatever the size of
    the returns; Adam is nearly scale-invariant, so this changes little beyond robustness. Like their code we
    leave the ratio unclipped by default (``ratio_clip=0.2`` clips it as PPO does). The clip trades reach for
    precision: on the toy task of ``benchmarks/adaptation_toy.py``, whose best weights lie inside the range near
    the start (20 seeds, 3 iterations), it lowers the mean error to the best weight from 0.072 to 0.032, because
    20 steps on 10 draws chase the luckiest draw; but it holds ``mu`` within about 0.1 of where an iteration
    began, so 3 iterations from 0.5 cannot reach a best weight at the end of the range. On trained models
    (``benchmarks/results/adaptation_settings``, 3 seeds each, 101 x 5) unclipped adaptation more than doubles the
    Hv of MOSB Walker2d medium-replay (0.118 to 0.289e7, EU 822 to 913), whose front rises to ``w_bc = 1``, and
    raises MOSB Walker2d and Hopper medium (0.405 to 0.463e7, 0.937 to 1.001e7) and leaves HalfCheetah and Swimmer
    amateur and MOSB HalfCheetah medium within their seeds' spread.
    ``mu`` is projected back onto ``[w_bc_min, 1]`` after each step, which keeps the returned weight one the
    policy was trained for.

    :param model: the preference-conditioned model (a PRMORL, or anything with its ``predict_batch``)
    :param env: an env id, a Gymnasium env or an SB3 ``VecEnv`` (re-made by id with the arguments it was made
        with, see :func:`~sb3_prmorl.rollout.resolve_env`); ``None`` uses ``model.env_id``
    :param preferences: target preferences; ``None`` is the evaluation grid (101 points for 2 objectives)
    :param settings: the method's settings (``None``: the paper's, :class:`GradientAdaptation`)
    :param rollouts: how the episodes run (``None``: :class:`AdaptationRollouts`'s defaults)
    :param seed: seed of the weight draws and of the episode resets
    :return: the adapted weights, with the settings and per-iteration history in ``metadata``
    """
    settings = settings or GradientAdaptation()
    rollouts = rollouts or AdaptationRollouts()
    prefs = _target_preferences(model, preferences)
    low, high = _weight_range(model)
    start = default_bc_weight(model) if settings.init_mean is None else float(settings.init_mean)
    if not low <= start <= high:
        raise ValueError(f"init_mean must lie in [bc_weight_min, 1] = [{low}, {high}], got {start}")
    env_id, made_kwargs = resolve_env(env, model)
    options = rollouts.options(made_kwargs)
    n_iterations, n_trajectories = settings.n_iterations, settings.n_trajectories
    min_std, max_std = settings.std_bounds
    n_prefs, n_objectives = prefs.shape
    mean = th.full((n_prefs,), start, dtype=th.float64, requires_grad=True)
    log_std = th.full((n_prefs,), math.log(settings.init_std), dtype=th.float64, requires_grad=True)
    # Adam's moments are per element, so one optimiser over all preferences updates each independently.
    optimizer = th.optim.Adam([mean, log_std], lr=settings.learning_rate)
    generator = th.Generator().manual_seed(seed)
    seeds = episode_seeds(seed, n_prefs, n_iterations * n_trajectories, ADAPTATION_STREAM)
    history: dict[str, list] = {"mean": [], "std": [], "utility": []}

    for iteration in range(n_iterations):
        with th.no_grad():
            draws = sample_truncated_normal(mean, log_std.exp(), low, high, n_trajectories, generator)
            old_log_prob = truncated_normal_log_prob(draws, mean[:, None], log_std.exp()[:, None], low, high)
        columns = slice(iteration * n_trajectories, (iteration + 1) * n_trajectories)
        returns = rollout_preferences(
            model,
            env_id,
            np.repeat(prefs, n_trajectories, axis=0),
            draws.numpy().reshape(-1),
            seeds[:, columns].reshape(-1),
            **options,
        ).returns.reshape(n_prefs, n_trajectories, n_objectives)
        utilities = np.einsum("pko,po->pk", returns, prefs)
        advantages = th.as_tensor(_normalised_advantages(utilities))
        history["mean"].append(mean.detach().numpy().tolist())
        history["std"].append(log_std.detach().exp().numpy().tolist())
        history["utility"].append(utilities.mean(axis=1).tolist())

        for _ in range(settings.n_updates):
            log_prob = truncated_normal_log_prob(draws, mean[:, None], log_std.exp()[:, None], low, high)
            surrogate = clipped_surrogate(th.exp(log_prob - old_log_prob), advantages, settings.ratio_clip)
            # Summed over preferences so each preference's gradient does not shrink with their number.
            loss = -surrogate.mean(dim=1).sum()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            with th.no_grad():
                mean.clamp_(low, high)
                log_std.clamp_(math.log(min_std), math.log(max_std))

    history["mean"].append(mean.detach().numpy().tolist())
    history["std"].append(log_std.detach().exp().numpy().tolist())
    metadata = {
        "method": "gradient",
        **asdict(settings),
        "seed": seed,
        "env_id": env_id,
        "history": history,
    }
    return BCWeightTable(prefs, mean.detach().numpy().clip(low, high), metadata)


def adapt_oracle(
    model: PreferencePolicy,
    env: str | gym.Env | Any | None,
    preferences: np.ndarray | list[float] | None = None,
    settings: OracleAdaptation | None = None,
    rollouts: AdaptationRollouts | None = None,
    seed: int = 0,
) -> BCWeightTable:
    """
    The oracle: ``grid_size`` equidistant weights in ``[w_bc_min, 1]``, each run for ``n_episodes`` episodes at
    every preference (in batched rollouts of up to ``max_batch_episodes`` episodes, the same reset seeds for
    every weight of a preference), and the weight with the best mean utility kept. It shows how much a perfect
    adaptation could gain, at ``grid_size x n_episodes`` episodes per preference.

    :param model: the preference-conditioned model
    :param env: an env id, a Gymnasium env or an SB3 ``VecEnv`` (re-made by id with the arguments it was made
        with, see :func:`~sb3_prmorl.rollout.resolve_env`); ``None`` uses ``model.env_id``
    :param preferences: target preferences; ``None`` is the evaluation grid
    :param settings: the grid (``None``: :class:`OracleAdaptation`'s defaults)
    :param rollouts: how the episodes run
    :param seed: seed of the episode resets
    :return: the best weight per preference, with every candidate's utility in ``metadata``
    """
    settings = settings or OracleAdaptation()
    rollouts = rollouts or AdaptationRollouts()
    prefs = _target_preferences(model, preferences)
    low, high = _weight_range(model)
    env_id, made_kwargs = resolve_env(env, model)
    options = rollouts.options(made_kwargs)
    grid_size, n_episodes = settings.grid_size, settings.n_episodes
    n_prefs, n_objectives = prefs.shape
    grid = np.linspace(low, high, grid_size)
    # Rows ordered (preference, candidate, episode); every candidate of a preference sees the same resets.
    seeds = episode_seeds(seed, n_prefs, n_episodes, ADAPTATION_STREAM)
    returns = rollout_preferences(
        model,
        env_id,
        np.repeat(prefs, grid_size * n_episodes, axis=0),
        np.tile(np.repeat(grid, n_episodes), n_prefs),
        np.repeat(seeds[:, None, :], grid_size, axis=1).reshape(-1),
        **options,
    ).returns.reshape(n_prefs, grid_size, n_episodes, n_objectives)
    utilities = np.einsum("pgeo,po->pg", returns, prefs) / n_episodes
    best = np.argmax(utilities, axis=1)
    metadata = {
        "method": "oracle",
        "grid": grid.tolist(),
        "utilities": utilities.tolist(),
        "oracle_episodes": n_episodes,
        "seed": seed,
        "env_id": env_id,
    }
    return BCWeightTable(prefs, grid[best], metadata)
