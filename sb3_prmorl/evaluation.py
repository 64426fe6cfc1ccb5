"""Evaluation of a preference-conditioned policy over many preferences at once: the approximate Pareto front.

The protocol is the paper's (Section 5): 101 equidistant preferences for 2 objectives (an integer simplex
lattice otherwise), 5 episodes per preference from random resets, the vector returns averaged per preference,
then hypervolume against a reference point (the origin by default), sparsity of the non-dominated averaged
returns and the expected utility ``mean_w w . R(w)``. Every preference's episodes run in one batched rollout,
so the policy is called once per time step for all of them.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from sb3_prmorl._io import atomic_path, write_text_atomic
from sb3_prmorl.metrics import (
    expected_utility,
    expected_utility_max,
    hypervolume,
    maximum_utility_loss,
    pareto_front,
    sparsity,
)
from sb3_prmorl.preferences import check_preferences, evaluation_preferences
from sb3_prmorl.rollout import EpisodeBatch, run_episodes

#: Seed streams, so that evaluation and weight adaptation never reuse each other's episode seeds.
EVALUATION_STREAM = 0
ADAPTATION_STREAM = 1
#: The most episodes stepped together by default: each MuJoCo env holds about 1 MB, and the rollout engine keeps
#: its envs between calls, so the oracle's 101 x 20 x 5 episodes go in several batches.
MAX_BATCH_EPISODES = 2048


class PreferencePolicy(Protocol):
    """What evaluation needs from a model: the PRMORL attributes below and a batched, unchecked predict."""

    n_objectives: int
    bc_weight_min: float
    env_id: str | None
    bc_weights: Any

    def predict_batch(
        self,
        observations: np.ndarray,
        preferences: np.ndarray,
        bc_weights: np.ndarray,
        deterministic: bool = True,
    ) -> np.ndarray: ...


def resolve_env_id(env: str | gym.Env | Any | None, model: Any = None) -> str:
    """
    The Gymnasium id to roll out in: the string itself, ``env.spec.id`` for a Gymnasium env, the first
    sub-env's spec for an SB3 ``VecEnv``, or ``model.env_id`` when ``env`` is ``None``.

    :param env: an env id, a Gymnasium env, an SB3 ``VecEnv`` or ``None``
    :param model: the model, whose ``env_id`` is used when ``env`` is ``None``
    :return: the env id
    :raises ValueError: when no registered id can be found
    """
    if env is None:
        env_id = getattr(model, "env_id", None)
        if not env_id:
            raise ValueError("no env given and the model has no env_id; pass an env id or a Gymnasium env")
        return str(env_id)
    if isinstance(env, str):
        return env
    spec = getattr(env, "spec", None)
    if spec is None and hasattr(env, "envs"):
        spec = getattr(env.envs[0], "spec", None)
    if spec is None and hasattr(env, "get_attr"):
        spec = env.get_attr("spec")[0]
    if spec is None or not getattr(spec, "id", None):
        raise ValueError(
            f"cannot find a registered Gymnasium id for {type(env).__name__}: create it with gymnasium.make "
            "or pass the env id as a string"
        )
    return str(spec.id)


def episode_seeds(seed: int, n_rows: int, n_episodes: int, stream: int = EVALUATION_STREAM) -> np.ndarray:
    """
    Reset seeds derived from ``(seed, stream, row, episode)`` alone, so a preference's episodes do not change
    when the preference grid or the number of episodes around it does.

    :param seed: the base seed (>= 0)
    :param n_rows: number of rows (preferences, or preference x weight candidates)
    :param n_episodes: episodes per row
    :param stream: separates users of the same base seed (evaluation, adaptation iteration ...)
    :return: ``uint32`` seeds as int64, shape ``(n_rows, n_episodes)``
    """
    if seed < 0 or stream < 0:
        raise ValueError(f"seed and stream must be >= 0, got seed={seed}, stream={stream}")
    seeds = np.empty((n_rows, n_episodes), dtype=np.int64)
    for row in range(n_rows):
        for episode in range(n_episodes):
            seeds[row, episode] = np.random.SeedSequence((seed, stream, row, episode)).generate_state(1)[0]
    return seeds


def _conditioned_policy(
    model: PreferencePolicy, preferences: np.ndarray, bc_weights: np.ndarray, deterministic: bool
) -> Any:
    """The batched policy of :func:`run_episodes`: episode ``i`` acts with ``preferences[i]``, ``bc_weights[i]``."""

    def policy(observations: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return model.predict_batch(observations, preferences[idx], bc_weights[idx], deterministic=deterministic)

    return policy


def rollout_preferences(
    model: PreferencePolicy,
    env_id: str,
    preferences: np.ndarray,
    bc_weights: np.ndarray,
    seeds: np.ndarray,
    deterministic: bool = True,
    max_steps: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    backend: str = "auto",
    progress_bar: bool = False,
    max_batch_episodes: int | None = MAX_BATCH_EPISODES,
) -> EpisodeBatch:
    """
    One episode per row, each acting with its own preference and behaviour-cloning weight, all rows in one
    batched rollout with one ``model.predict_batch`` call per time step (or in consecutive batches of at most
    ``max_batch_episodes`` rows, which bounds the memory of the envs).

    :param model: the preference-conditioned model
    :param env_id: the Gymnasium id
    :param preferences: one preference per episode, shape ``(M, n_objectives)``
    :param bc_weights: one ``w_bc`` per episode, shape ``(M,)``
    :param seeds: one reset seed per episode, shape ``(M,)``
    :param deterministic: act deterministically
    :param max_steps: cut episodes after this many steps (``None``: the env's own limit)
    :param env_kwargs: keyword arguments for the env
    :param backend: the rollout backend (see :func:`sb3_prmorl.rollout.run_episodes`)
    :param progress_bar: show a progress bar over time steps
    :param max_batch_episodes: the most episodes stepped together; ``None``: all of them
    :return: the episodes' undiscounted vector returns (``(M, n_objectives)``, float64) and lengths
    """
    preferences = np.ascontiguousarray(preferences, dtype=np.float32)
    bc_weights = np.ascontiguousarray(np.asarray(bc_weights, dtype=np.float32).reshape(-1))
    seeds = np.asarray(seeds, dtype=np.int64).reshape(-1)
    if not (len(preferences) == len(bc_weights) == len(seeds)):
        raise ValueError(
            f"need one preference, bc weight and seed per episode, got {len(preferences)}, "
            f"{len(bc_weights)} and {len(seeds)}"
        )
    if len(seeds) == 0:
        raise ValueError("no episodes to run: need at least one preference")
    if max_batch_episodes is not None and max_batch_episodes < 1:
        raise ValueError(f"max_batch_episodes must be >= 1 or None, got {max_batch_episodes}")
    chunk = len(seeds) if max_batch_episodes is None else max_batch_episodes
    returns, lengths = [], []
    # The policy's own randomness (the Diffusion policy's candidate noise) comes from torch's generator, seeded
    # here from the reset seeds: the rollout is reproducible, and the caller's generator is left as it was.
    device = th.device(getattr(model, "device", "cpu"))
    with th.random.fork_rng(devices=[device.index or 0] if device.type == "cuda" else []):
        th.manual_seed(int(np.random.SeedSequence(seeds.tolist()).generate_state(1)[0]))
        for start in range(0, len(seeds), chunk):
            rows = slice(start, start + chunk)
            batch = run_episodes(
                env_id,
                _conditioned_policy(model, preferences[rows], bc_weights[rows], deterministic),
                seeds[rows].tolist(),
                max_steps=max_steps,
                env_kwargs=env_kwargs,
                backend=backend,
                progress_bar=progress_bar,
            )
            returns.append(np.asarray(batch.returns, dtype=np.float64))
            lengths.append(np.asarray(batch.lengths))
    result = EpisodeBatch(returns=np.concatenate(returns), lengths=np.concatenate(lengths), trajectories=None)
    if result.returns.shape != (len(seeds), model.n_objectives):
        raise ValueError(
            f"{env_id} gave returns of shape {result.returns.shape}, but the model has {model.n_objectives} "
            f"objectives and {len(seeds)} episodes were run"
        )
    return result


def default_bc_weight(model: PreferencePolicy) -> float:
    """
    The ``w_bc`` used without an adapted table: the model's ``default_bc_weight`` where it has one (PRMORL
    does), else the middle of the training range ``[w_bc_min, 1]`` (the mean of the uniform training
    distribution; 0.6 for the default ``w_bc_min = 0.2``). Models without a ``w_bc`` input (the baselines)
    ignore the value.

    :param model: the model
    """
    value = getattr(model, "default_bc_weight", None)
    if value is not None:
        return float(value)
    return 0.5 * (float(getattr(model, "bc_weight_min", 0.0)) + 1.0)


def resolve_bc_weights(
    model: PreferencePolicy, preferences: np.ndarray, bc_weight: float | np.ndarray | None
) -> np.ndarray:
    """
    One ``w_bc`` per preference: the model's adapted table (``model.bc_weights``) or :func:`default_bc_weight`
    for ``None``, the same value for a float, the given values for an array.

    :param model: the model
    :param preferences: shape ``(n_preferences, n_objectives)``
    :param bc_weight: ``None``, a float, or an array of shape ``(n_preferences,)``
    :return: shape ``(n_preferences,)``, float64, within ``[0, 1]``
    """
    n_preferences = len(preferences)
    if bc_weight is None:
        table = getattr(model, "bc_weights", None)
        if table is not None:
            weights = np.asarray(table.lookup(preferences), dtype=np.float64).reshape(-1)
        else:
            weights = np.full(n_preferences, default_bc_weight(model))
    else:
        weights = np.asarray(bc_weight, dtype=np.float64)
        if weights.ndim == 0:
            weights = np.full(n_preferences, float(weights))
        if weights.shape != (n_preferences,):
            raise ValueError(
                f"bc_weight must be a float or have one entry per preference ({n_preferences}), "
                f"got shape {np.shape(bc_weight)}"
            )
    if not np.all(np.isfinite(weights)) or np.any(weights < 0) or np.any(weights > 1):
        raise ValueError(f"bc weights must lie in [0, 1], got values in [{weights.min()}, {weights.max()}]")
    return weights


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
        from sb3_prmorl.plotting import plot_pareto_front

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
    :param env: an env id, a Gymnasium env or an SB3 ``VecEnv``; ``None`` uses ``model.env_id``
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
    env_id = resolve_env_id(env, model)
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
    return ParetoFrontResult.from_returns(
        preferences,
        batch.returns.reshape(len(preferences), n_episodes, n_objectives),
        weights,
        ref_point=None if ref_point is None else np.asarray(ref_point, dtype=np.float64),
        metadata=metadata,
        episode_lengths=batch.lengths.reshape(len(preferences), n_episodes),
    )


class ParetoFrontCallback(BaseCallback):
    """
    Evaluate the approximate Pareto front every ``eval_freq`` calls of ``on_step`` (gradient steps for an
    offline learner) and log ``eval/hypervolume``, ``eval/sparsity`` and ``eval/expected_utility``.

    :param eval_env: an env id, a Gymnasium env or an SB3 ``VecEnv``; ``None`` uses the model's ``env_id``
    :param eval_freq: evaluate every this many steps (> 0)
    :param preferences: the target preferences; ``None`` is the paper's grid
    :param n_episodes: episodes per preference
    :param bc_weight: as in :func:`evaluate_pareto_front`
    :param ref_point: the hypervolume reference point; ``None`` is the origin
    :param seed: base seed of the episode resets (the same at every evaluation, so evaluations compare)
    :param max_steps: cut episodes after this many steps
    :param best_model_save_path: save the model with the best hypervolume here (``model.save``), if given
    :param log_path: write each evaluation's result to ``<log_path>/pareto_front_<step>.json``, if given
    :param backend: the rollout backend
    :param verbose: 1 prints a line per evaluation
    """

    def __init__(
        self,
        eval_env: str | gym.Env | Any | None = None,
        eval_freq: int = 10_000,
        preferences: np.ndarray | None = None,
        n_episodes: int = 5,
        bc_weight: float | np.ndarray | None = None,
        ref_point: np.ndarray | list[float] | None = None,
        seed: int = 0,
        max_steps: int | None = None,
        best_model_save_path: str | os.PathLike[str] | None = None,
        log_path: str | os.PathLike[str] | None = None,
        backend: str = "auto",
        verbose: int = 1,
    ) -> None:
        super().__init__(verbose=verbose)
        if eval_freq < 1:
            raise ValueError(f"eval_freq must be >= 1, got {eval_freq}")
        self.eval_env = eval_env
        self.eval_freq = eval_freq
        self.preferences = preferences
        self.n_episodes = n_episodes
        self.bc_weight = bc_weight
        self.ref_point = ref_point
        self.seed = seed
        self.max_steps = max_steps
        self.best_model_save_path = None if best_model_save_path is None else Path(best_model_save_path)
        self.log_path = None if log_path is None else Path(log_path)
        self.backend = backend
        self.best_result: ParetoFrontResult | None = None
        self.last_result: ParetoFrontResult | None = None
        self.history: list[tuple[int, ParetoFrontResult]] = []

    def _on_step(self) -> bool:
        if self.n_calls % self.eval_freq == 0:
            self.evaluate()
        return True

    def evaluate(self) -> ParetoFrontResult:
        """Evaluate now, log the metrics, and keep (and optionally save) the best result so far."""
        result = evaluate_pareto_front(
            self.model,
            self.eval_env,
            preferences=self.preferences,
            n_episodes=self.n_episodes,
            bc_weight=self.bc_weight,
            seed=self.seed,
            ref_point=self.ref_point,
            max_steps=self.max_steps,
            backend=self.backend,
        )
        step = int(self.num_timesteps)
        result.metadata["num_timesteps"] = step
        self.last_result = result
        self.history.append((step, result))
        self.logger.record("eval/hypervolume", result.hypervolume)
        self.logger.record("eval/sparsity", result.sparsity)
        self.logger.record("eval/expected_utility", result.expected_utility)
        if self.log_path is not None:
            result.to_json(self.log_path / f"pareto_front_{step}.json")
        if self.best_result is None or result.hypervolume > self.best_result.hypervolume:
            self.best_result = result
            if self.best_model_save_path is not None:
                # Through a temporary file, so an interrupted save never leaves a broken best model.
                with atomic_path(self.best_model_save_path / "best_model.zip") as tmp:
                    self.model.save(tmp)
        if self.verbose >= 1:
            print(
                f"Eval at step {step}: hypervolume={result.hypervolume:.6g} sparsity={result.sparsity:.6g} "
                f"expected_utility={result.expected_utility:.6g} (best {self.best_result.hypervolume:.6g})"
            )
        self.logger.dump(step)
        return result
