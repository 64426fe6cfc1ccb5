"""Figures in the style of the paper: approximate Pareto fronts over the data (Figures 4 and 5) and the adapted
behaviour-cloning weight per preference (Figure 6).

matplotlib is an optional dependency (``pip install sb3-prmorl[plot]``), imported only when a figure is made.
Figures are built as ``matplotlib.figure.Figure`` objects, never through ``pyplot``, so making one changes no
global state and needs no display.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from sb3_prmorl._io import atomic_path
from sb3_prmorl.bc_weights import BCWeightTable
from sb3_prmorl.metrics import pareto_front

PLOT_EXTRA_HINT = "plotting needs matplotlib: pip install sb3-prmorl[plot]"


def _figure_class() -> Any:
    """The matplotlib ``Figure`` class, or an ImportError that says how to install it."""
    try:
        from matplotlib.figure import Figure
    except ImportError as error:
        raise ImportError(PLOT_EXTRA_HINT) from error
    return Figure


def _new_axes(ax: Any, projection: str | None = None) -> tuple[Any, Any]:
    """The given axes and its figure, or a fresh figure with one axes."""
    if ax is not None:
        return ax.figure, ax
    figure = _figure_class()(figsize=(5.0, 4.0), layout="constrained")
    return figure, figure.add_subplot(projection=projection)


def save_figure(figure: Any, path: str | os.PathLike[str], dpi: int = 150) -> Path:
    """
    Save a figure atomically; the format follows the file's extension (PNG without one).

    :param figure: a matplotlib figure
    :param path: the file path
    :param dpi: resolution of raster formats
    :return: the path
    """
    target = Path(path)
    with atomic_path(target) as tmp:
        figure.savefig(tmp, format=target.suffix.lstrip(".").lower() or "png", dpi=dpi)
    return target


def _finish(figure: Any, ax: Any, title: str | None, legend_loc: str, path: str | os.PathLike[str] | None) -> Any:
    """Title, legend and (when a path is given) the atomic save every figure ends with."""
    if title:
        ax.set_title(title)
    ax.legend(loc=legend_loc, fontsize="small")
    if path is not None:
        save_figure(figure, path)
    return figure


def plot_pareto_front(
    returns: np.ndarray,
    preferences: np.ndarray | None = None,
    dataset_returns: np.ndarray | None = None,
    path: str | os.PathLike[str] | None = None,
    ax: Any = None,
    title: str | None = None,
    objective_names: list[str] | None = None,
    colorbar: bool = True,
) -> Any:
    """
    The approximate Pareto front: the policy's (averaged) vector returns coloured by their preference, over the
    dataset's trajectory returns in grey, as the paper's Figures 4 and 5. Two objectives give a plane plot,
    three a 3-D scatter.

    :param returns: the policy's returns, one row per preference, shape ``(n, n_objectives)``
    :param preferences: the preference of each row, for the colours (by the first objective's weight)
    :param dataset_returns: the dataset's trajectory returns (``dataset.trajectory_returns()``), drawn behind
    :param path: save the figure there (atomically), if given
    :param ax: a matplotlib axes to draw on (a 3-D one for 3 objectives); a new figure when ``None``
    :param title: the title
    :param objective_names: axis labels; ``objective 1, ...`` by default
    :param colorbar: draw the preference colour bar beside a two-objective plot (figures of several panels draw
        one for all of them instead)
    :return: the figure
    """
    returns = np.asarray(returns, dtype=np.float64)
    if returns.ndim != 2 or returns.shape[1] not in (2, 3):
        raise ValueError(f"returns must have shape (n, 2) or (n, 3) to be plotted, got {returns.shape}")
    n_objectives = returns.shape[1]
    if preferences is not None and np.shape(preferences) != returns.shape:
        raise ValueError(f"preferences must match returns' shape {returns.shape}, got {np.shape(preferences)}")
    if dataset_returns is not None and (np.ndim(dataset_returns) != 2 or np.shape(dataset_returns)[1] != n_objectives):
        raise ValueError(f"dataset_returns must have shape (n, {n_objectives}), got {np.shape(dataset_returns)}")
    names = objective_names or [f"objective {k + 1}" for k in range(n_objectives)]
    if n_objectives == 3:
        return _plot_front_3d(returns, preferences, dataset_returns, path, ax, title, names)
    figure, ax = _new_axes(ax)
    if dataset_returns is not None:
        data = np.asarray(dataset_returns, dtype=np.float64)
        ax.scatter(*data.T, s=4, c="0.7", alpha=0.5, linewidths=0, label="dataset trajectories")
    colours = None if preferences is None else np.asarray(preferences)[:, 0]
    points = ax.scatter(*returns.T, s=14, c=colours, cmap="viridis", vmin=0.0, vmax=1.0, label="policy")
    if colours is not None and colorbar:
        figure.colorbar(points, ax=ax, label=f"preference for {names[0]}")
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    return _finish(figure, ax, title, "best", path)


def plot_fronts(
    fronts: dict[str, np.ndarray],
    dataset_returns: np.ndarray | None = None,
    path: str | os.PathLike[str] | None = None,
    ax: Any = None,
    title: str | None = None,
    objective_names: list[str] | None = None,
) -> Any:
    """
    Several methods' approximate Pareto fronts on one two-objective plot, each in its own colour, over the
    dataset's trajectory returns (grey) and the data's own front (black), so that what a method adds to the data
    shows at a glance.

    :param fronts: each method's label and its returns, one row per preference, shape ``(n, 2)``
    :param dataset_returns: the dataset's trajectory returns (``dataset.trajectory_returns()``), drawn behind with
        their non-dominated front
    :param path: save the figure there (atomically), if given
    :param ax: a matplotlib axes to draw on; a new figure when ``None``
    :param title: the title
    :param objective_names: axis labels; ``objective 1, objective 2`` by default
    :return: the figure
    """
    for label, returns in fronts.items():
        if np.ndim(returns) != 2 or np.shape(returns)[1] != 2:
            raise ValueError(f"the front of {label!r} must have shape (n, 2), got {np.shape(returns)}")
    names = objective_names or ["objective 1", "objective 2"]
    figure, ax = _new_axes(ax)
    if dataset_returns is not None:
        data = np.asarray(dataset_returns, dtype=np.float64)
        ax.scatter(*data.T, s=6, c="0.7", alpha=0.6, linewidths=0, label="dataset trajectories")
        ax.plot(*_staircase(pareto_front(data)).T, c="black", lw=1.0, label="data's front")
    for label, returns in fronts.items():
        front = _staircase(pareto_front(np.asarray(returns, dtype=np.float64)))
        (line,) = ax.plot(*front.T, lw=1.5, label=label)
        ax.scatter(*np.asarray(returns, dtype=np.float64).T, s=10, color=line.get_color(), alpha=0.7)
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    return _finish(figure, ax, title, "best", path)


def _staircase(front: np.ndarray) -> np.ndarray:
    """
    The outline of the region a two-objective front (sorted by the first objective, as
    :func:`~sb3_prmorl.metrics.pareto_front` gives it) dominates: its points joined by the corners below them.
    """
    corners = [front[0]]
    for previous, point in zip(front[:-1], front[1:], strict=True):
        corners.extend([[previous[0], point[1]], point])
    return np.asarray(corners)


def _plot_front_3d(
    returns: np.ndarray,
    preferences: np.ndarray | None,
    dataset_returns: np.ndarray | None,
    path: str | os.PathLike[str] | None,
    ax: Any,
    title: str | None,
    names: list[str],
) -> Any:
    """
    A 3-objective front: the 3-D scatter and, on a new figure, its three pairwise projections beside it (a 3-D
    cloud alone is hard to read). Each point's colour is its preference read as RGB.
    """
    colours = "tab:blue" if preferences is None else np.clip(np.asarray(preferences, dtype=np.float64), 0.0, 1.0)
    data = None if dataset_returns is None else np.asarray(dataset_returns, dtype=np.float64)
    if ax is not None:
        figure, panels = ax.figure, [(ax, (0, 1, 2))]
    else:
        figure = _figure_class()(figsize=(16.0, 4.0), layout="constrained")
        panels = [(figure.add_subplot(1, 4, 1, projection="3d"), (0, 1, 2))]
        panels += [(figure.add_subplot(1, 4, k + 2), pair) for k, pair in enumerate(((0, 1), (0, 2), (1, 2)))]
    for panel, axes in panels:
        if data is not None:
            panel.scatter(*data[:, axes].T, s=4, c="0.7", alpha=0.5, linewidths=0, label="dataset trajectories")
        panel.scatter(*returns[:, axes].T, s=14, c=colours, label="policy (colour: preference as RGB)")
        panel.set_xlabel(names[axes[0]])
        panel.set_ylabel(names[axes[1]])
        if len(axes) == 3:
            panel.set_zlabel(names[axes[2]])
            # Constrained layout does not see the 3-D labels; shrink the box so the z label stays off the next panel.
            panel.set_box_aspect(None, zoom=0.85)
    if title:
        figure.suptitle(title)
    panels[0][0].legend(loc="best", fontsize="small")
    if path is not None:
        save_figure(figure, path)
    return figure


def plot_bc_weights(
    table: BCWeightTable,
    dataset: Any = None,
    path: str | os.PathLike[str] | None = None,
    ax: Any = None,
    title: str | None = None,
    n_bins: int = 20,
) -> Any:
    """
    The adapted ``w_bc`` against the first objective's preference weight, as the paper's Figure 6: over a heatmap
    of the utility of every candidate weight when the table comes from the oracle, with the data's density of
    behaviour preferences (orange) when a dataset is given. Two objectives only.

    :param table: the adapted weights (from :func:`~sb3_prmorl.adaptation.adapt_bc_weights`)
    :param dataset: an :class:`~sb3_prmorl.data.MODataset`; its behaviour preferences (stored, else estimated)
        give the density curve
    :param path: save the figure there (atomically), if given
    :param ax: a matplotlib axes to draw on; a new figure when ``None``
    :param title: the title
    :param n_bins: histogram bins of the density curve
    :return: the figure
    """
    if table.n_objectives != 2:
        raise ValueError(f"plot_bc_weights draws 2-objective tables, this one has {table.n_objectives} objectives")
    figure, ax = _new_axes(ax)
    order = np.argsort(table.preferences[:, 0])
    x = table.preferences[order, 0]
    utilities = table.metadata.get("utilities")
    grid = table.metadata.get("grid")
    if utilities is not None and grid is not None and len(x) > 1:
        # Per-preference min-max scaling: brightness shows the best weight of each preference, as in Figure 6.
        values = np.asarray(utilities, dtype=np.float64)[order]
        span = values.max(axis=1, keepdims=True) - values.min(axis=1, keepdims=True)
        scaled = (values - values.min(axis=1, keepdims=True)) / np.where(span > 0, span, 1.0)
        mesh = ax.pcolormesh(x, np.asarray(grid), scaled.T, shading="nearest", cmap="magma")
        figure.colorbar(mesh, ax=ax, label="utility (scaled per preference)")
    ax.plot(x, table.weights[order], color="tab:blue", marker="o", markersize=3, label="adapted $w_{bc}$")
    ax.set_xlabel("preference for objective 1")
    ax.set_ylabel("$w_{bc}$")
    ax.set_xlim(0.0, 1.0)
    if dataset is not None:
        stored = getattr(dataset, "behaviour_preferences", None)
        prefs = stored if stored is not None else dataset.estimated_preferences()
        counts, edges = np.histogram(np.asarray(prefs)[:, 0], bins=n_bins, range=(0.0, 1.0))
        density = ax.twinx()
        density.plot(0.5 * (edges[1:] + edges[:-1]), counts, color="tab:orange", label="data density")
        density.set_ylabel("trajectories per bin", color="tab:orange")
        density.set_ylim(bottom=0)
    return _finish(figure, ax, title, "upper left", path)
