"""Behaviour-cloning weights per preference: the adapted table and the ``w_bc`` a model acts with.

PRMORL's networks take ``w_bc`` as an extra preference dimension. :class:`BCWeightTable` holds the weights that
adaptation (:mod:`sb3_prmorl.adaptation`) found at a set of preferences and interpolates between them;
:func:`resolve_bc_weights` turns a table, a float or an array into one weight per preference. Plain numpy, so that
evaluation, plotting and the algorithm can all depend on it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_prmorl.preferences import check_preferences

#: The default lower bound of the ``w_bc`` range ``[w_bc_min, 1]`` that PRMORL trains on.
DEFAULT_BC_WEIGHT_MIN = 0.2


class BCWeightTable:
    """
    Adapted behaviour-cloning weights at a set of preferences, with a lookup for any preference.

    For 2 objectives the lookup interpolates linearly along the simplex edge (in ``w_0``) and holds the end
    values beyond the adapted range. For 3 objectives, when the adapted preferences are a whole simplex lattice
    (:func:`~sb3_prmorl.preferences.simplex_lattice`, as adaptation uses), it interpolates barycentrically within
    the lattice triangle that holds the preference. Otherwise it takes the nearest adapted preference (Euclidean).

    :param preferences: the adapted preferences, shape ``(n, n_objectives)``
    :param weights: the ``w_bc`` of each, shape ``(n,)``, within ``[0, 1]``
    :param metadata: how the table was made (method, settings, per-iteration history), JSON-compatible values
    """

    def __init__(
        self,
        preferences: np.ndarray | list[list[float]],
        weights: np.ndarray | list[float],
        metadata: dict[str, Any] | None = None,
    ) -> None:
        prefs = np.asarray(preferences, dtype=np.float64)
        if prefs.ndim != 2 or prefs.shape[0] == 0:
            raise ValueError(f"preferences must have shape (n, n_objectives) with n >= 1, got {prefs.shape}")
        self.preferences = check_preferences(prefs, prefs.shape[1])
        self.weights = np.asarray(weights, dtype=np.float64).reshape(-1)
        if self.weights.shape != (len(self.preferences),):
            raise ValueError(f"need one weight per preference ({len(self.preferences)}), got shape {np.shape(weights)}")
        if not np.all(np.isfinite(self.weights)) or np.any((self.weights < 0) | (self.weights > 1)):
            raise ValueError(f"weights must lie in [0, 1], got values in [{self.weights.min()}, {self.weights.max()}]")
        self.metadata: dict[str, Any] = dict(metadata or {})
        if self.n_objectives == 2:
            # np.interp wants increasing, distinct abscissae: average the weights of repeated preferences.
            self._edge_x, inverse = np.unique(self.preferences[:, 0], return_inverse=True)
            self._edge_y = np.bincount(inverse, weights=self.weights) / np.bincount(inverse)
        self._lattice = _lattice_weights(self.preferences, self.weights) if self.n_objectives == 3 else None

    @property
    def n_objectives(self) -> int:
        """Number of objectives."""
        return int(self.preferences.shape[1])

    def __len__(self) -> int:
        return len(self.preferences)

    def lookup(self, preferences: np.ndarray | list[float]) -> np.ndarray:
        """
        The ``w_bc`` for each preference.

        :param preferences: one preference or one per row (normalised to sum to 1)
        :return: shape ``(n,)``
        """
        prefs = check_preferences(preferences, self.n_objectives)
        if self.n_objectives == 2:
            return np.interp(prefs[:, 0], self._edge_x, self._edge_y)
        if self._lattice is not None:
            return _triangle_interpolation(prefs, *self._lattice)
        distances = ((prefs[:, None, :] - self.preferences[None, :, :]) ** 2).sum(axis=2)
        return self.weights[np.argmin(distances, axis=1)]

    def to_dict(self) -> dict[str, Any]:
        """The table as JSON-compatible values."""
        return {"preferences": self.preferences.tolist(), "weights": self.weights.tolist(), "metadata": self.metadata}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> BCWeightTable:
        """
        Rebuild a table from :meth:`to_dict` output.

        :param data: the dict
        """
        missing = [key for key in ("preferences", "weights") if key not in data]
        if missing:
            raise ValueError(f"not a BCWeightTable: missing keys {missing}")
        return cls(data["preferences"], data["weights"], data.get("metadata"))

    def __repr__(self) -> str:
        method = self.metadata.get("method", "?")
        return (
            f"BCWeightTable(n_preferences={len(self)}, n_objectives={self.n_objectives}, method={method!r}, "
            f"weights in [{self.weights.min():.3g}, {self.weights.max():.3g}])"
        )


def _lattice_weights(preferences: np.ndarray, weights: np.ndarray) -> tuple[int, np.ndarray] | None:
    """
    ``(divisions, grid)`` when the 3-objective preferences are every point of one simplex lattice, with
    ``grid[i_0, i_1]`` the weight of the point ``(i_0, i_1, divisions - i_0 - i_1) / divisions`` (repeated points
    averaged); else ``None``.
    """
    smallest = preferences[preferences > 1e-9].min()
    divisions = int(round(1.0 / smallest))
    points = preferences * divisions
    integer = np.round(points).astype(np.int64)
    if divisions < 1 or not np.allclose(points, integer, atol=1e-6):
        return None
    total = np.zeros((divisions + 1, divisions + 1))
    count = np.zeros_like(total)
    np.add.at(total, (integer[:, 0], integer[:, 1]), weights)
    np.add.at(count, (integer[:, 0], integer[:, 1]), 1.0)
    if np.count_nonzero(count) != (divisions + 1) * (divisions + 2) // 2:
        return None
    return divisions, np.divide(total, count, out=np.full_like(total, np.nan), where=count > 0)


def _triangle_interpolation(preferences: np.ndarray, divisions: int, grid: np.ndarray) -> np.ndarray:
    """
    Barycentric interpolation of 3-objective lattice weights: with ``u = d w``, ``i = floor(u)`` and
    ``r = u - i``, the fractions sum to 1 or 2. Sum 1: the upward triangle ``i + e_j`` with weights ``r_j``;
    sum 2: the downward triangle ``i + 1 - e_j`` with weights ``1 - r_j``; sum 0: the lattice point ``i``.
    """
    scaled = preferences * divisions
    floor = np.floor(scaled + 1e-9).astype(np.int64)
    fraction = np.clip(scaled - floor, 0.0, 1.0)
    excess = divisions - floor.sum(axis=1)
    upward = (excess == 1)[:, None]
    eye = np.eye(3, dtype=np.int64)
    # vertices[n, j]: the triangle's j-th corner; a lattice point (excess 0) indexes past the grid, clipped here
    # and replaced below.
    vertices = np.minimum(floor[:, None, :] + np.where(upward[:, :, None], eye, 1 - eye), divisions)
    coefficients = np.where(upward, fraction, 1.0 - fraction)
    result = (coefficients * grid[vertices[..., 0], vertices[..., 1]]).sum(axis=1)
    on_point = excess == 0
    result[on_point] = grid[floor[on_point, 0], floor[on_point, 1]]
    return result


def default_bc_weight(model: Any) -> float:
    """
    The ``w_bc`` used without an adapted table: the model's ``default_bc_weight`` where it has one (PRMORL
    does), else the middle of the training range ``[w_bc_min, 1]`` (the mean of the uniform training
    distribution; 0.6 for the default ``w_bc_min = 0.2``, which a model without a ``bc_weight_min`` gets).
    Models without a ``w_bc`` input (the baselines) are not given the value; evaluation only records it.

    :param model: the model (any object: its ``default_bc_weight`` and ``bc_weight_min`` are read if present)
    """
    value = getattr(model, "default_bc_weight", None)
    if value is not None:
        return float(value)
    return 0.5 * (float(getattr(model, "bc_weight_min", DEFAULT_BC_WEIGHT_MIN)) + 1.0)


def resolve_bc_weights(model: Any, preferences: np.ndarray, bc_weight: float | np.ndarray | None) -> np.ndarray:
    """
    One ``w_bc`` per preference: the model's adapted table (``model.bc_weights``) or :func:`default_bc_weight`
    for ``None``, the same value for a float, the given values for an array.

    :param model: the model (any object: its ``bc_weights`` table is read if present)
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


def takes_bc_weights(model: Any) -> bool:
    """
    Whether the model acts with a ``w_bc`` input, as its class says by ``takes_bc_weight`` (PRMORL's is true, the
    baselines' false; a class that does not say takes none). Read from the class, not the instance, whose
    attributes come from the model file (files saved before the baselines lost their ``w_bc`` attributes still
    hold them).

    :param model: anything with a ``predict_batch`` method
    """
    return bool(getattr(type(model), "takes_bc_weight", False))
