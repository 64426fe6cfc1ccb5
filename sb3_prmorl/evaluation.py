"""Evaluation of a preference-conditioned policy over many preferences at once: the approximate Pareto front.

The protocol is the paper's (Section 5): 101 equidistant preferences for 2 objectives (an integer simplex
lattice otherwise), 5 episodes per preference from random resets, the vector returns averaged per preference,
then hypervolume against a reference point (the origin by default), sparsity of the non-dominated averaged
returns and the expected utility ``mean_w w . R(w)``. Every preference's episodes run in one batched rollout
(:func:`sb3_prmorl.rollout.rollout_preferences`), so the policy is called once per time step for all of them.
:class:`ParetoFrontResult` holds the outcome and reads and writes it as JSON; the callback that evaluates during
training is :class:`sb3_prmorl.callbacks.ParetoFrontCallback`.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.bc_weights import default_bc_weight, resolve_bc_weights
from sb3_prmorl.metrics import (
    expected_utility,
    expected_utility_max,
    hypervolume,
    maximum_utility_loss,
    pareto_front,
    sparsity,
)
from sb3_prmorl.plotting import plot_pareto_front
from sb3_prmorl.preferences import check_preferences, evaluation_preferences
from sb3_prmorl.rollout import (
    EVALUATION_STREAM,
    PreferencePolicy,
    episode_seeds,
    resolve_env,
    rollout_preferences,
)

# Re-exported: evaluation was their home before the rollout engine and the w_bc helpers had modules of their own.
__all__ = [
    "ParetoFrontResult",
    "PreferencePolicy",
    "default_bc_weight",
    "episode_seeds",
    "evaluate_pareto_front",
    "resolve_bc_weights",
    "resolve_env",
    "rollout_preferences",
]


@dataclass
class ParetoFrontResult:
    """
    The outcome of :func:`evaluate_pareto_front`.

    :param preferences: the evaluated preferences, shape ``(n_preferences, n_objectives)``
    :param episode_returns: every episode's vector return, shape ``(n_preferences, n_episodes, n_objectives)``
    :param mean_returns: the per-preference average, shape ``(n_preferences, n_objectives)``
    :param front: the non-dominated mean returns, sorted by the first objective
    :param hypervolume: hypervolume of the mean returns against ``ref_point``
    :param sparsity: sparsity of the non-dominated mean returns
    :param expected_utility: the paper's EU, mean over preferences of ``w . R(w)`` (the return reached at ``w``);
        :attr:`expected_utility_max` is the EUM of morl-baselines, and :meth:`maximum_utility_loss` compares the
        front with a reference front
    :param bc_weights: the ``w_bc`` used at each preference, shape ``(n_preferences,)``
    :param ref_point: the hypervolume reference point, shape ``(n_objectives,)``
    :param metadata: how the result was made (env id, seed, ...), JSON-compatible values
    :param episode_lengths: every episode's length, shape ``(n_preferences, n_episodes)``, where known
    """

    preferences: np.ndarray
    episode_returns: np.ndarray
    mean_returns: np.ndarray
    front: np.ndarray
    hypervolume: float
    sparsity: float
    expected_utility: float
    bc_weights: np.ndarray
    ref_point: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)
    episode_lengths: np.ndarray | None = None

    _ARRAYS = ("preferences", "episode_returns", "mean_returns", "front", "bc_weights", "ref_point")

    @classmethod
    def from_returns(
        cls,
        preferences: np.ndarray,
        episode_returns: np.ndarray,
        bc_weights: np.ndarray,
        ref_point: np.ndarray | None = None,
        metadata: dict[str, Any] | None = None,
        episode_lengths: np.ndarray | None = None,
    ) -> ParetoFrontResult:
        """
        Average the episodes per preference and compute the front and its metrics.

        :param preferences: shape ``(n_preferences, n_objectives)``
        :param episode_returns: shape ``(n_preferences, n_episodes, n_objectives)``
        :param bc_weights: shape ``(n_preferences,)``
        :param ref_point: the hypervolume reference point; ``None`` is the origin
        :param metadata: provenance to keep with the result
        :param episode_lengths: every episode's length, shape ``(n_preferences, n_episodes)``, if known
        """
        preferences = np.asarray(preferences, dtype=np.float64)
        episode_returns = np.asarray(episode_returns, dtype=np.float64)
        if episode_returns.ndim != 3 or episode_returns.shape[::2] != preferences.shape:
            raise ValueError(
                f"episode_returns must have shape (n_preferences, n_episodes, n_objectives) = "
                f"({preferences.shape[0]}, n_episodes, {preferences.shape[1]}), got {episode_returns.shape}"
            )
        n_objectives = preferences.shape[1]
        ref = np.zeros(n_objectives) if ref_point is None else np.asarray(ref_point, dtype=np.float64).reshape(-1)
        mean_returns = episode_returns.mean(axis=1)
        return cls(
            preferences=preferences,
            episode_returns=episode_returns,
            mean_returns=mean_returns,
            front=pareto_front(mean_returns),
            hypervolume=hypervolume(mean_returns, ref),
            sparsity=sparsity(mean_returns),
            expected_utility=expected_utility(preferences, mean_returns),
            bc_weights=np.asarray(bc_weights, dtype=np.float64).reshape(-1),
            ref_point=ref,
            metadata=dict(metadata or {}),
            episode_lengths=None if episode_lengths is None else np.asarray(episode_lengths, dtype=np.int64),
        )

    @property
    def expected_utility_max(self) -> float:
        """EUM (morl-baselines' ``expected_utility``): the mean over the preferences of the front's best ``w . v``."""
        return expected_utility_max(self.preferences, self.front)

    def maximum_utility_loss(self, reference_points: np.ndarray) -> float:
        """
        Maximum utility loss of the front against a reference front at the evaluated preferences
        (morl-baselines' ``maximum_utility_loss``): ``max_w (max_r w . r - max_v w . v)``.

        :param reference_points: the reference front's vector returns, shape ``(n_points, n_objectives)``
        :return: the largest loss over the preferences (negative when the front beats the reference everywhere)
        """
        return maximum_utility_loss(self.preferences, self.front, reference_points)

    def to_dict(self) -> dict[str, Any]:
        """The result as JSON-compatible values (arrays become nested lists)."""
        out: dict[str, Any] = {name: getattr(self, name).tolist() for name in self._ARRAYS}
        out.update(
            hypervolume=float(self.hypervolume),
            sparsity=float(self.sparsity),
            expected_utility=float(self.expected_utility),
            # A property of preferences and front: from_dict ignores the key, so files written before it existed
            # read the same; written for readers of the JSON.
            expected_utility_max=self.expected_utility_max,
            metadata=self.metadata,
        )
        if self.episode_lengths is not None:
            out["episode_lengths"] = self.episode_lengths.tolist()
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ParetoFrontResult:
        """
        Rebuild a result from :meth:`to_dict` output.

        :param data: the dict
        """
        missing = [name for name in (*cls._ARRAYS, "hypervolume", "sparsity", "expected_utility") if name not in data]
        if missing:
            raise ValueError(f"not a ParetoFrontResult: missing keys {missing}")
        n_objectives = len(data["ref_point"])
        arrays = {name: np.asarray(data[name], dtype=np.float64) for name in cls._ARRAYS}
        # An empty front loses its width in JSON ([]); give it back.
        arrays["front"] = arrays["front"].reshape(-1, n_objectives)
        return cls(
            **arrays,
            hypervolume=float(data["hypervolume"]),
            sparsity=float(data["sparsity"]),
            expected_utility=float(data["expected_utility"]),
            metadata=dict(data.get("metadata", {})),
            episode_lengths=None if data.get("episode_lengths") is None else np.asarray(data["episode_lengths"]),
        )

    def to_json(self, path: str | os.PathLike[str] | None = None) -> str:
        """
        The result as JSON text, also written atomically to ``path`` when given.

        :param path: a file to write, or ``None``
        :return: the JSON text
        """
        text = json.dumps(self.to_dict(), indent=1)
        if path is not None:
            write_text_atomic(path, text)
        return text

    @classmethod
    def from_json(cls, source: str | os.PathLike[str]) -> ParetoFrontResult:
        """
        Read a result written by :meth:`to_json`.

        :param source: a file path, or the JSON text itself
        """
        if isinstance(source, str) and source.lstrip().startswith("{"):
            text = source
        else:
            path = Path(source)
            if not path.is_file():
                raise FileNotFoundError(f"no ParetoFrontResult JSON file at {path}")
            text = path.read_text(encoding="utf-8")
        return cls.from_dict(json.loads(text))

    def plot(self, path: str | os.PathLike[str] | None = None, dataset: Any = None, ax: Any = None) -> Any:
        """
        Plot the averaged returns coloured by preference over the dataset's trajectory returns (grey), as the
        paper's Figures 4 and 5. Needs matplotlib (``pip install sb3-prmorl[plot]``).

        :param path: save the figure there (atomically), if given
        :param dataset: an :class:`~sb3_prmorl.data.MODataset` whose ``trajectory_returns()`` are drawn behind
        :param ax: a matplotlib axes to draw on; a new figure when ``None``
        :return: the matplotlib figure
        """
        dataset_returns = None if dataset is None else dataset.trajectory_returns()
        return plot_pareto_front(self.mean_returns, self.preferences, dataset_returns=dataset_returns, path=path, ax=ax)

    def __repr__(self) -> str:
        return (
            f"ParetoFrontResult(n_preferences={len(self.preferences)}, n_episodes={self.episode_returns.shape[1]}, "
            f"front={len(self.front)}, hypervolume={self.hypervolume:.6g}, sparsity={self.sparsity:.6g}, "
            f"expected_utility={self.expected_utility:.6g})"
        )


def evaluate_pareto_front(
    model: PreferencePolicy,
    env: str | gym.Env | Any | None = None,
    preferences: np.ndarray | None = None,
    n_episodes: int = 5,
    bc_weight: float | np.ndarray | None = None,
    seed: int = 0,
    ref_point: np.ndarray | list[float] | None = None,
    deterministic: bool = True,
    max_steps: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    backend: str = "auto",
    progress_bar: bool = False,
) -> ParetoFrontResult:
    """
    Roll the policy out at every preference and measure its approximate Pareto front (the paper's protocol).

    All ``n_preferences x n_episodes`` episodes run in one batched rollout; episode ``e`` of preference ``i``
    resets with a seed derived from ``(seed, i, e)``, and a stochastic policy's own draws (the Diffusion policy's
    candidate actions) come from a torch generator seeded from those seeds, so results are reproducible.

    :param model: the preference-conditioned model (a PRMORL, or anything with its ``predict_batch``)
    :param env: an env id, a Gymnasium env or an SB3 ``VecEnv`` (re-made by id with the arguments it was made
        with, see :func:`~sb3_prmorl.rollout.resolve_env`); ``None`` uses ``model.env_id``
    :param preferences: the target preferences; ``None`` is the paper's grid (101 points for 2 objectives)
    :param n_episodes: episodes per preference (5 in the paper)
    :param bc_weight: ``w_bc`` per preference: ``None`` looks it up in the model's adapted table
        (``model.bc_weights``) or, without one, uses :func:`default_bc_weight`; a float fixes it; an array
        gives one per preference
    :param seed: base seed of the episode resets
    :param ref_point: the hypervolume reference point; ``None`` is the origin
    :param deterministic: act deterministically
    :param max_steps: cut episodes after this many steps (``None``: the env's own limit)
    :param env_kwargs: keyword arguments for the env
    :param backend: the rollout backend (see :func:`sb3_prmorl.rollout.run_episodes`)
    :param progress_bar: show a progress bar over time steps
    :return: the front, its metrics and every episode's returns
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    env_id, made_kwargs = resolve_env(env, model)
    env_kwargs = {**made_kwargs, **(env_kwargs or {})}
    n_objectives = int(model.n_objectives)
    if preferences is None:
        preferences = evaluation_preferences(n_objectives)
    preferences = check_preferences(preferences, n_objectives)
    if ref_point is not None and np.asarray(ref_point).reshape(-1).shape[0] != n_objectives:
        raise ValueError(f"ref_point must have {n_objectives} entries, got {np.shape(ref_point)}")
    weights = resolve_bc_weights(model, preferences, bc_weight)
    seeds = episode_seeds(seed, len(preferences), n_episodes, EVALUATION_STREAM)

    batch = rollout_preferences(
        model,
        env_id,
        np.repeat(preferences, n_episodes, axis=0),
        np.repeat(weights, n_episodes),
        seeds.reshape(-1),
        deterministic=deterministic,
        max_steps=max_steps,
        env_kwargs=env_kwargs,
        backend=backend,
        progress_bar=progress_bar,
    )
    metadata = {"env_id": env_id, "seed": int(seed), "n_episodes": int(n_episodes), "deterministic": deterministic}
    if max_steps is not None:
        metadata["max_steps"] = int(max_steps)
    if env_kwargs:
        metadata["env_kwargs"] = {key: repr(value) for key, value in env_kwargs.items()}
    return ParetoFrontResult.from_returns(
        preferences,
        batch.returns.reshape(len(preferences), n_episodes, n_objectives),
        weights,
        ref_point=None if ref_point is None else np.asarray(ref_point, dtype=np.float64),
        metadata=metadata,
        episode_lengths=batch.lengths.reshape(len(preferences), n_episodes),
    )
