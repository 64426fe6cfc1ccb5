"""Preferences over objectives: simplex grids, behaviour-preference estimates, P(w | tau), and w_hat.

A preference ``w`` is a point of the probability simplex; the utility of a vector return ``R`` is ``w . R``.
PRMORL appends the behaviour-cloning weight ``w_bc`` as one more preference dimension (the augmented
preference ``w_hat = ((1 - w_bc) * w, w_bc)``), so one network serves every trade-off between the
objectives and between return and imitation.
"""

from __future__ import annotations

import itertools
import logging
import math

import numpy as np
import torch as th

logger = logging.getLogger(__name__)

#: Lattice divisions of the evaluation grid, by number of objectives (2 objectives: 101 points).
DEFAULT_GRID_DIVISIONS = {2: 100, 3: 13}


def simplex_lattice(n_objectives: int, divisions: int) -> np.ndarray:
    """
    All preferences whose entries are multiples of ``1 / divisions``, built from integer compositions
    (so no float filtering by ``sum == 1``).

    For two objectives the rows run ``[0, 1], [1/d, 1 - 1/d], ..., [1, 0]``.

    :param n_objectives: number of objectives (>= 1)
    :param divisions: number of equal steps along each edge of the simplex (>= 1)
    :return: array of shape ``(C(divisions + n - 1, n - 1), n_objectives)``
    """
    if n_objectives < 1:
        raise ValueError(f"n_objectives must be >= 1, got {n_objectives}")
    if divisions < 1:
        raise ValueError(f"divisions must be >= 1, got {divisions}")
    rows = [
        counts
        for counts in itertools.product(range(divisions + 1), repeat=n_objectives - 1)
        if sum(counts) <= divisions
    ]
    lattice = np.array([(*counts, divisions - sum(counts)) for counts in rows], dtype=np.int64)
    return (lattice / divisions).astype(np.float64)


def evaluation_preferences(n_objectives: int, divisions: int | None = None) -> np.ndarray:
    """
    The paper's evaluation grid: 101 equidistant preferences for 2 objectives, an integer lattice otherwise.

    :param n_objectives: number of objectives
    :param divisions: lattice divisions; ``None`` takes :data:`DEFAULT_GRID_DIVISIONS` (100 for 2 objectives)
    :return: array of shape ``(n_preferences, n_objectives)``
    """
    if divisions is None:
        divisions = DEFAULT_GRID_DIVISIONS.get(n_objectives, 6)
    return simplex_lattice(n_objectives, divisions)


def behaviour_preferences(returns: np.ndarray) -> np.ndarray:
    """
    Approximate behaviour preference of each trajectory: ``w_tau = R(tau) / ||R(tau)||_1``.

    An objective whose returns go negative in the data is first shifted by its minimum, so that every
    estimate lies on the simplex; an all-zero return gets the uniform preference.

    :param returns: undiscounted vector returns, shape ``(n_trajectories, n_objectives)``
    :return: preferences, shape ``(n_trajectories, n_objectives)``, float64
    """
    returns = np.asarray(returns, dtype=np.float64)
    if returns.ndim != 2 or returns.shape[0] == 0:
        raise ValueError(f"returns must have shape (n_trajectories, n_objectives), got {returns.shape}")
    if not np.all(np.isfinite(returns)):
        raise ValueError("returns contain NaN or inf")
    minima = returns.min(axis=0)
    negative = minima < 0
    if negative.any():
        logger.info(
            "Objectives %s have negative returns; shifting them by the dataset minimum %s "
            "before estimating behaviour preferences.",
            np.flatnonzero(negative).tolist(),
            minima[negative].tolist(),
        )
        returns = returns - np.where(negative, minima, 0.0)
    totals = returns.sum(axis=1, keepdims=True)
    uniform = np.full_like(returns, 1.0 / returns.shape[1])
    safe_totals = np.where(totals > 0, totals, 1.0)
    return np.where(totals > 0, returns / safe_totals, uniform)


def check_preferences(preference: np.ndarray | list[float], n_objectives: int) -> np.ndarray:
    """
    Validate user preferences and normalise them onto the simplex.

    :param preference: one preference of length ``n_objectives`` or an array of them, one per row
    :param n_objectives: expected length of each preference
    :return: array of shape ``(n, n_objectives)`` whose rows sum to 1
    :raises ValueError: on a wrong length, NaN, inf, a negative entry or an all-zero row
    """
    prefs = np.asarray(preference, dtype=np.float64)
    if prefs.ndim == 1:
        prefs = prefs[None]
    if prefs.ndim != 2 or prefs.shape[1] != n_objectives:
        raise ValueError(
            f"preference must have length {n_objectives} (one entry per objective), got shape {np.shape(preference)}"
        )
    if not np.all(np.isfinite(prefs)):
        raise ValueError(f"preference contains NaN or inf: {prefs[~np.isfinite(prefs).all(axis=1)][0].tolist()}")
    if np.any(prefs < 0):
        raise ValueError(f"preference entries must be >= 0, got {prefs[(prefs < 0).any(axis=1)][0].tolist()}")
    totals = prefs.sum(axis=1, keepdims=True)
    if np.any(totals <= 0):
        raise ValueError("preference must have a positive entry; got an all-zero preference")
    return prefs / totals


#: How PRMORL feeds (w, w_bc) to its networks: "separate" keeps w at full scale beside w_bc; "augmented" is the
#: paper's w_hat = ((1 - w_bc) w, w_bc). Both carry the same information in n_objectives + 1 numbers.
PREFERENCE_INPUTS = ("separate", "augmented")


def augment_preferences(preferences: th.Tensor, bc_weights: th.Tensor) -> th.Tensor:
    """
    The augmented preference ``w_hat = ((1 - w_bc) * w, w_bc)``.

    :param preferences: shape ``(batch, n_objectives)``
    :param bc_weights: shape ``(batch,)`` or ``(batch, 1)``
    :return: shape ``(batch, n_objectives + 1)``
    """
    bc_weights = bc_weights.reshape(-1, 1).to(preferences.dtype)
    return th.cat(((1.0 - bc_weights) * preferences, bc_weights), dim=1)


def preference_features(preferences: th.Tensor, bc_weights: th.Tensor, mode: str = "separate") -> th.Tensor:
    """
    The preference part of PRMORL's network input.

    ``"augmented"`` is the paper's ``w_hat``; as ``w_bc`` goes to 1 it shrinks ``w`` towards 0, so a network sees
    ever smaller differences between preferences exactly where it should imitate the data of that preference.
    ``"separate"`` is ``(w, w_bc)``: the same information with ``w`` at full scale.

    :param preferences: shape ``(batch, n_objectives)``
    :param bc_weights: shape ``(batch,)`` or ``(batch, 1)``
    :param mode: one of :data:`PREFERENCE_INPUTS`
    :return: shape ``(batch, n_objectives + 1)``
    """
    if mode == "augmented":
        return augment_preferences(preferences, bc_weights)
    if mode == "separate":
        return th.cat((preferences, bc_weights.reshape(-1, 1).to(preferences.dtype)), dim=1)
    raise ValueError(f"preference_input must be one of {PREFERENCE_INPUTS}, got {mode!r}")


def clip_preferences(preferences: th.Tensor, low: th.Tensor, high: th.Tensor) -> th.Tensor:
    """
    Each preference moved into the box ``[low, high]`` (per objective) and back onto the simplex: for 2 objectives,
    the nearest preference whose weights lie within the bounds.

    :param preferences: simplex rows, shape ``(batch, n_objectives)``
    :param low: lower bound per objective, shape ``(n_objectives,)``
    :param high: upper bound per objective, shape ``(n_objectives,)``
    """
    clipped = th.minimum(th.maximum(preferences, low), high)
    return clipped / clipped.sum(dim=1, keepdim=True)


def sample_dirichlet(n: int, n_objectives: int, generator: th.Generator | None = None, device=None) -> th.Tensor:
    """Uniform samples from the simplex (flat Dirichlet), by normalising exponential draws."""
    draws = -th.log(th.rand(n, n_objectives, generator=generator, device=device).clamp_min(1e-12))
    return draws / draws.sum(dim=1, keepdim=True)


def _simplex_plane_basis(n_objectives: int, device=None, dtype=th.float32) -> th.Tensor:
    """An orthonormal basis, shape ``(n - 1, n)``, of the hyperplane ``sum(w) = 0``."""
    ones = th.ones(n_objectives, 1, dtype=th.float64)
    # QR of [1, I] gives 1/sqrt(n) first, then an orthonormal complement.
    q, _ = th.linalg.qr(th.cat((ones, th.eye(n_objectives, dtype=th.float64)), dim=1))
    return q[:, 1:n_objectives].T.contiguous().to(device=device, dtype=dtype)


def sample_near_preferences(
    anchors: th.Tensor,
    theta: float,
    generator: th.Generator | None = None,
    max_rounds: int = 10_000,
) -> th.Tensor:
    """
    Draw one preference per row from ``Uniform{w in simplex : 1 - cos(w, anchor) <= 2 * theta}``.

    ``theta = 0`` returns the anchors themselves; ``theta >= 0.5`` admits the whole simplex (flat Dirichlet).
    In between, rejection sampling runs for the whole batch at once: proposals are uniform in a cube of the
    simplex plane around each anchor that covers its admissible cap, so acceptance stays high even for a
    small theta, and accepted points are uniform on the cap.

    :param anchors: behaviour preferences, shape ``(batch, n_objectives)``, rows on the simplex
    :param theta: the PrefID filtering threshold (>= 0)
    :param generator: torch generator, for reproducibility
    :param max_rounds: a bound on rejection rounds (a safeguard; never reached in practice)
    :return: shape ``(batch, n_objectives)``
    """
    if theta < 0:
        raise ValueError(f"theta must be >= 0, got {theta}")
    batch, n_objectives = anchors.shape
    if theta == 0 or n_objectives == 1:
        return anchors.clone()
    if theta >= 0.5:
        return sample_dirichlet(batch, n_objectives, generator, anchors.device).to(anchors.dtype)

    cos_min = 1.0 - 2.0 * theta
    anchor_norm = anchors.norm(dim=1)
    # Any simplex point within the angle has norm in [1/sqrt(n), 1]; the law of cosines then bounds its
    # distance to the anchor by the larger endpoint value, and no two simplex points are over sqrt(2) apart.
    candidates = th.stack([th.full_like(anchor_norm, 1.0 / math.sqrt(n_objectives)), th.ones_like(anchor_norm)])
    dist_sq = candidates**2 + anchor_norm**2 - 2.0 * candidates * anchor_norm * cos_min
    radius = dist_sq.max(dim=0).values.clamp(min=0.0).sqrt().clamp(max=math.sqrt(2.0))
    basis = _simplex_plane_basis(n_objectives, anchors.device, anchors.dtype)

    result = anchors.clone()
    pending = th.arange(batch, device=anchors.device)
    for _ in range(max_rounds):
        offsets = (th.rand(len(pending), n_objectives - 1, generator=generator, device=anchors.device) * 2 - 1).to(
            anchors.dtype
        ) * radius[pending, None]
        proposal = anchors[pending] + offsets @ basis
        cosine = (proposal * anchors[pending]).sum(dim=1) / (proposal.norm(dim=1) * anchor_norm[pending]).clamp_min(
            1e-12
        )
        accepted = (proposal >= 0).all(dim=1) & (cosine >= cos_min)
        result[pending[accepted]] = proposal[accepted].clamp_min(0.0)
        pending = pending[~accepted]
        if len(pending) == 0:
            break
    # Rows still pending after max_rounds keep their anchor, which always satisfies the bound.
    return result / result.sum(dim=1, keepdim=True)
