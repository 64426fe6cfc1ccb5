"""The offline multi-objective dataset: a flat table of transitions cut into trajectories."""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import spaces

from sb3_prmorl.metrics import pareto_front
from sb3_prmorl.preferences import behaviour_preferences


class DatasetError(ValueError):
    """A dataset that cannot be used; the message names the source, the key and the problem."""


@dataclass
class MODataset:
    """
    Offline multi-objective RL data, stored as flat arrays over transitions (trajectories back to back).

    :param observations: shape ``(N, obs_dim)``
    :param actions: shape ``(N, act_dim)``
    :param rewards: vector rewards, shape ``(N, n_objectives)``
    :param next_observations: shape ``(N, obs_dim)``
    :param terminals: true where the episode ended in a terminal state (no bootstrapping), shape ``(N,)``
    :param timeouts: true where the episode was cut by a time limit (bootstrapping goes on), shape ``(N,)``
    :param trajectory_lengths: length of each trajectory, summing to ``N``
    :param behaviour_preferences: the preference each trajectory was collected with, shape
        ``(n_trajectories, n_objectives)``, or ``None`` where unknown (PRMORL then estimates it)
    :param env_id: the Gymnasium id of the environment the data come from, if known
    :param action_low: lower action bound, shape ``(act_dim,)``; ``None`` means -1
    :param action_high: upper action bound, shape ``(act_dim,)``; ``None`` means +1
    :param metadata: provenance: how, when and from what the data were made (JSON-compatible values)
    """

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_observations: np.ndarray
    terminals: np.ndarray
    timeouts: np.ndarray
    trajectory_lengths: np.ndarray
    behaviour_preferences: np.ndarray | None = None
    env_id: str | None = None
    action_low: np.ndarray | None = None
    action_high: np.ndarray | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.observations = np.asarray(self.observations, dtype=np.float32)
        self.actions = np.asarray(self.actions, dtype=np.float32)
        self.rewards = np.asarray(self.rewards, dtype=np.float32)
        self.next_observations = np.asarray(self.next_observations, dtype=np.float32)
        self.terminals = np.asarray(self.terminals).astype(bool).reshape(-1)
        self.timeouts = np.asarray(self.timeouts).astype(bool).reshape(-1)
        self.trajectory_lengths = np.asarray(self.trajectory_lengths, dtype=np.int64).reshape(-1)
        if self.rewards.ndim == 1:
            self.rewards = self.rewards[:, None]
        if self.behaviour_preferences is not None:
            self.behaviour_preferences = np.asarray(self.behaviour_preferences, dtype=np.float32)
        act_dim = self.actions.shape[1] if self.actions.ndim == 2 else 0
        low = -1.0 if self.action_low is None else self.action_low
        high = 1.0 if self.action_high is None else self.action_high
        self.action_low = np.broadcast_to(np.asarray(low, dtype=np.float32), (act_dim,)).copy()
        self.action_high = np.broadcast_to(np.asarray(high, dtype=np.float32), (act_dim,)).copy()

    # --- construction -------------------------------------------------------------------------------------

    @classmethod
    def from_trajectories(
        cls,
        trajectories: Sequence[Mapping[str, np.ndarray]],
        env_id: str | None = None,
        source: str = "<trajectories>",
        **kwargs: Any,
    ) -> MODataset:
        """
        Build a dataset from per-trajectory dicts with keys ``observations``, ``actions``, ``rewards``,
        ``next_observations``, ``terminals`` and optionally ``timeouts`` and ``preference``
        (one row, or one per step with identical rows).

        :param trajectories: the trajectories
        :param env_id: Gymnasium id of their environment
        :param source: a name for error messages (a file path, for example)
        :param kwargs: further :class:`MODataset` fields (``metadata``, ``action_low``, ...)
        """
        if len(trajectories) == 0:
            raise DatasetError(f"{source}: the dataset is empty (no trajectories)")
        required = ("observations", "actions", "rewards", "next_observations", "terminals")
        for index, trajectory in enumerate(trajectories):
            for key in required:
                if key not in trajectory:
                    raise DatasetError(f"{source}: trajectory {index} has no key '{key}'")
        lengths = np.array([len(t["observations"]) for t in trajectories], dtype=np.int64)

        def stack(key: str) -> np.ndarray:
            try:
                return np.concatenate([np.asarray(t[key]) for t in trajectories], axis=0)
            except (TypeError, ValueError) as error:  # ragged widths, scalars, objects...
                raise DatasetError(f"{source}: '{key}' cannot be joined into one array ({error})") from error

        terminals = stack("terminals").astype(bool).reshape(-1)
        if all("timeouts" in t for t in trajectories):
            timeouts = stack("timeouts").astype(bool).reshape(-1)
        else:
            timeouts = np.zeros_like(terminals)
        preferences = None
        if all("preference" in t for t in trajectories):
            n_objectives = np.asarray(trajectories[0]["rewards"]).reshape(lengths[0], -1).shape[1]
            # Stored per step (D4MORL) or once; the rows of one trajectory are identical.
            preferences = np.stack(
                [np.asarray(t["preference"], dtype=np.float32).reshape(-1, n_objectives)[0] for t in trajectories]
            )
        dataset = cls(
            observations=stack("observations"),
            actions=stack("actions"),
            rewards=stack("rewards"),
            next_observations=stack("next_observations"),
            terminals=terminals,
            timeouts=timeouts,
            trajectory_lengths=lengths,
            behaviour_preferences=preferences,
            env_id=env_id,
            **kwargs,
        )
        dataset.validate(source)
        return dataset

    # --- sizes and structure ------------------------------------------------------------------------------

    @property
    def n_transitions(self) -> int:
        """Number of transitions ``N``."""
        return int(self.observations.shape[0])

    @property
    def n_trajectories(self) -> int:
        """Number of trajectories."""
        return int(self.trajectory_lengths.shape[0])

    @property
    def obs_dim(self) -> int:
        """Observation size."""
        return int(self.observations.shape[1])

    @property
    def act_dim(self) -> int:
        """Action size."""
        return int(self.actions.shape[1])

    @property
    def n_objectives(self) -> int:
        """Number of objectives."""
        return int(self.rewards.shape[1])

    @property
    def observation_space(self) -> spaces.Box:
        """An unbounded Box of the observation shape."""
        return spaces.Box(-np.inf, np.inf, shape=(self.obs_dim,), dtype=np.float32)

    @property
    def action_space(self) -> spaces.Box:
        """The Box of the action bounds."""
        return spaces.Box(self.action_low, self.action_high, dtype=np.float32)

    @property
    def trajectory_starts(self) -> np.ndarray:
        """Index of each trajectory's first transition, shape ``(n_trajectories,)``."""
        return np.concatenate(([0], np.cumsum(self.trajectory_lengths)[:-1])).astype(np.int64)

    def trajectory_ids(self) -> np.ndarray:
        """The trajectory of each transition, shape ``(N,)``."""
        return np.repeat(np.arange(self.n_trajectories, dtype=np.int64), self.trajectory_lengths)

    def trajectory_returns(self) -> np.ndarray:
        """Undiscounted vector return of each trajectory, shape ``(n_trajectories, n_objectives)``, float64."""
        return np.add.reduceat(self.rewards.astype(np.float64), self.trajectory_starts, axis=0)

    def estimated_preferences(self) -> np.ndarray:
        """Approximate behaviour preference ``R(tau) / ||R(tau)||_1`` of each trajectory (SPEC's w_tau)."""
        return behaviour_preferences(self.trajectory_returns())

    def behaviour_front(self) -> np.ndarray:
        """The non-dominated trajectory returns (the paper's column "B"), sorted by the first objective."""
        return pareto_front(self.trajectory_returns())

    def select_trajectories(self, indices: Sequence[int] | np.ndarray) -> MODataset:
        """
        A new dataset holding only the given trajectories, in the given order.

        :param indices: trajectory indices
        """
        indices = np.asarray(indices, dtype=np.int64)
        starts, lengths = self.trajectory_starts[indices], self.trajectory_lengths[indices]
        rows = (
            np.concatenate([np.arange(s, s + n) for s, n in zip(starts, lengths, strict=True)])
            if len(indices)
            else np.zeros(0, int)
        )
        return MODataset(
            observations=self.observations[rows],
            actions=self.actions[rows],
            rewards=self.rewards[rows],
            next_observations=self.next_observations[rows],
            terminals=self.terminals[rows],
            timeouts=self.timeouts[rows],
            trajectory_lengths=lengths,
            behaviour_preferences=None if self.behaviour_preferences is None else self.behaviour_preferences[indices],
            env_id=self.env_id,
            action_low=self.action_low,
            action_high=self.action_high,
            metadata=dict(self.metadata),
        )

    # --- checks and summaries -----------------------------------------------------------------------------

    def validate(self, source: str = "<dataset>", n_objectives: int | None = None) -> None:
        """
        Check shapes, lengths, finiteness and action bounds.

        :param source: a name for error messages (a file path, for example)
        :param n_objectives: the number of objectives expected (an env's), if known
        :raises DatasetError: naming the source, the key and the problem
        """
        if self.n_transitions == 0 or self.n_trajectories == 0:
            raise DatasetError(f"{source}: the dataset is empty (no transitions)")
        two_d = {
            "observations": self.observations,
            "actions": self.actions,
            "rewards": self.rewards,
            "next_observations": self.next_observations,
        }
        for key, array in two_d.items():
            if array.ndim != 2:
                raise DatasetError(f"{source}: '{key}' must be 2-D (transitions x features), got shape {array.shape}")
        n = self.n_transitions
        for key, array in {**two_d, "terminals": self.terminals, "timeouts": self.timeouts}.items():
            if array.shape[0] != n:
                raise DatasetError(
                    f"{source}: '{key}' has {array.shape[0]} rows but 'observations' has {n} (mismatched lengths)"
                )
        if self.next_observations.shape[1] != self.obs_dim:
            raise DatasetError(
                f"{source}: 'next_observations' has {self.next_observations.shape[1]} columns, "
                f"'observations' has {self.obs_dim}"
            )
        if np.any(self.trajectory_lengths <= 0) or int(self.trajectory_lengths.sum()) != n:
            raise DatasetError(
                f"{source}: trajectory lengths sum to {int(self.trajectory_lengths.sum())} "
                f"(min {int(self.trajectory_lengths.min())}) but there are {n} transitions"
            )
        # An episode end inside a trajectory means the lengths and the end flags disagree.
        inner = np.ones(n, dtype=bool)
        inner[np.cumsum(self.trajectory_lengths) - 1] = False
        for key, flags in (("terminals", self.terminals), ("timeouts", self.timeouts)):
            if (flags & inner).any():
                row = int(np.flatnonzero(flags & inner)[0])
                raise DatasetError(
                    f"{source}: '{key}' is set at transition {row}, which is not the last step of its trajectory "
                    f"(trajectory lengths and episode ends disagree)"
                )
        for key, array in two_d.items():
            finite = np.isfinite(array)
            if not finite.all():
                row = int(np.flatnonzero(~finite.all(axis=1))[0])
                raise DatasetError(f"{source}: '{key}' contains NaN or inf (first at transition {row})")
        outside = (self.actions < self.action_low - 1e-6) | (self.actions > self.action_high + 1e-6)
        if outside.any():
            row, col = (int(i[0]) for i in np.nonzero(outside))
            raise DatasetError(
                f"{source}: 'actions' outside the bounds [{self.action_low[col]}, {self.action_high[col]}]: "
                f"transition {row}, dimension {col} is {self.actions[row, col]}"
            )
        if n_objectives is not None and self.n_objectives != n_objectives:
            raise DatasetError(
                f"{source}: 'rewards' has {self.n_objectives} objectives but the environment has {n_objectives}"
            )
        if self.behaviour_preferences is not None:
            if self.behaviour_preferences.shape != (self.n_trajectories, self.n_objectives):
                raise DatasetError(
                    f"{source}: 'preference' must have shape ({self.n_trajectories}, {self.n_objectives}), "
                    f"got {self.behaviour_preferences.shape}"
                )
            if not np.all(np.isfinite(self.behaviour_preferences)) or np.any(self.behaviour_preferences < 0):
                raise DatasetError(f"{source}: 'preference' contains NaN, inf or negative entries")

    def fingerprint(self) -> str:
        """
        A SHA-256 of the data's content (every array, in its dtype and shape, and the env id; not the metadata),
        as hex: equal for the same data whatever file format they came from, different after any change of a
        value. Benchmarks record it to tell results made on other data apart.
        """
        digest = hashlib.sha256(str(self.env_id).encode())
        for name in (
            "observations", "actions", "rewards", "next_observations", "terminals", "timeouts",
            "trajectory_lengths", "behaviour_preferences", "action_low", "action_high",
        ):  # fmt: skip
            array = getattr(self, name)
            if array is None:
                digest.update(f"{name}:none".encode())
                continue
            array = np.ascontiguousarray(array)
            digest.update(f"{name}:{array.dtype.str}:{array.shape}".encode())
            digest.update(array.tobytes())
        return digest.hexdigest()

    def summary(self) -> dict[str, Any]:
        """Sizes, per-objective return ranges and the behaviour front's size, as a JSON-compatible dict."""
        returns = self.trajectory_returns()
        return {
            "env_id": self.env_id,
            "n_trajectories": self.n_trajectories,
            "n_transitions": self.n_transitions,
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "n_objectives": self.n_objectives,
            "trajectory_length": {
                "min": int(self.trajectory_lengths.min()),
                "mean": float(self.trajectory_lengths.mean()),
                "max": int(self.trajectory_lengths.max()),
            },
            "return_min": returns.min(axis=0).tolist(),
            "return_mean": returns.mean(axis=0).tolist(),
            "return_max": returns.max(axis=0).tolist(),
            "terminal_fraction": float(self.terminals.mean()),
            "behaviour_front_size": int(len(self.behaviour_front())),
            "has_behaviour_preferences": self.behaviour_preferences is not None,
            "metadata": self.metadata,
        }

    def __repr__(self) -> str:
        return (
            f"MODataset(env_id={self.env_id!r}, trajectories={self.n_trajectories}, transitions={self.n_transitions}, "
            f"obs_dim={self.obs_dim}, act_dim={self.act_dim}, n_objectives={self.n_objectives})"
        )
