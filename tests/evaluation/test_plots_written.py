"""The Pareto-front and w_bc figures are written as PNG files, atomically."""

import importlib.util
import sys

import numpy as np
import pytest

from sb3_prmorl.adaptation import BCWeightTable
from sb3_prmorl.evaluation import ParetoFrontResult
from sb3_prmorl.plotting import plot_bc_weights, plot_pareto_front
from tests._data_helpers import random_dataset

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
needs_matplotlib = pytest.mark.skipif(
    importlib.util.find_spec("matplotlib") is None, reason="matplotlib (the [plot] extra) is not installed"
)


def front_result(n_objectives: int) -> ParetoFrontResult:
    rng = np.random.default_rng(0)
    prefs = rng.dirichlet(np.ones(n_objectives), size=11)
    return ParetoFrontResult.from_returns(prefs, rng.uniform(1, 5, size=(11, 3, n_objectives)), np.full(11, 0.5))


@needs_matplotlib
def test_pareto_front_png_over_dataset(tmp_path):
    path = tmp_path / "figs" / "front.png"
    figure = front_result(2).plot(path, dataset=random_dataset(lengths=(4,) * 30))
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert [p.name for p in path.parent.iterdir()] == ["front.png"]  # no temporary file left behind
    assert len(figure.axes[0].collections) == 2  # grey data, coloured front


@needs_matplotlib
def test_pareto_front_on_a_panel_of_a_larger_figure_can_leave_out_its_colour_bar():
    from matplotlib.figure import Figure

    figure = Figure()
    left, right = figure.subplots(1, 2)
    result = front_result(2)
    plot_pareto_front(result.mean_returns, result.preferences, ax=left, colorbar=False)
    assert len(figure.axes) == 2  # the two panels, no colour-bar axes
    plot_pareto_front(result.mean_returns, result.preferences, ax=right)
    assert len(figure.axes) == 3


@needs_matplotlib
def test_three_objective_front_png(tmp_path):
    path = tmp_path / "front3.png"
    result = front_result(3)
    figure = plot_pareto_front(
        result.mean_returns, result.preferences, random_dataset(n_objectives=3).trajectory_returns(), path
    )
    assert path.read_bytes()[:8] == PNG_MAGIC
    # The 3-D scatter and the three pairwise projections, each with the data behind the front.
    scatter, *projections = figure.axes[:4]
    assert scatter.name == "3d" and [ax.name for ax in projections] == ["rectilinear"] * 3
    assert [(ax.get_xlabel(), ax.get_ylabel()) for ax in projections] == [
        ("objective 1", "objective 2"),
        ("objective 1", "objective 3"),
        ("objective 2", "objective 3"),
    ]
    x, y = projections[2].collections[1].get_offsets().T
    np.testing.assert_allclose(np.stack((x, y), axis=1), result.mean_returns[:, 1:])


@needs_matplotlib
def test_bc_weight_png_with_oracle_heatmap_and_density(tmp_path):
    grid = np.linspace(0.2, 1.0, 5)
    prefs = np.stack([np.linspace(0, 1, 6), 1 - np.linspace(0, 1, 6)], axis=1)
    utilities = -((grid[None, :] - (0.3 + 0.5 * prefs[:, :1])) ** 2)
    table = BCWeightTable(
        prefs, grid[np.argmax(utilities, axis=1)], {"grid": grid.tolist(), "utilities": utilities.tolist()}
    )
    path = tmp_path / "wbc.png"
    figure = plot_bc_weights(table, dataset=random_dataset(lengths=(4,) * 30), path=path)
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert len(figure.axes) == 3  # weights, colour bar, density twin


def test_missing_matplotlib_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(ImportError, match=r"pip install sb3-prmorl\[plot\]"):
        plot_pareto_front(np.ones((2, 2)))
