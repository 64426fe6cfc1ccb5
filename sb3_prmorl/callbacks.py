"""SB3 callbacks of offline multi-objective training: the approximate Pareto front evaluated during ``learn``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_prmorl._io import atomic_path
from sb3_prmorl.evaluation import ParetoFrontResult, evaluate_pareto_front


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
