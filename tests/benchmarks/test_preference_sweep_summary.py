"""The preference sweep's summary: domination by the data's front, the data's best utility, the critic's value
against the discounted return, all checked on hand-made numbers."""

from __future__ import annotations

import numpy as np
from core import EpisodeOpenings
from preference_sweep import dominated_by, summarise


def test_a_point_is_dominated_only_when_some_front_point_is_no_worse_anywhere_and_better_somewhere():
    front = np.array([[3.0, 1.0], [1.0, 3.0]])
    points = np.array([[2.0, 1.0], [3.0, 1.0], [2.0, 2.0], [0.5, 3.0], [4.0, 0.0]])
    assert dominated_by(points, front).tolist() == [True, False, False, True, False]


def test_summary_against_hand_computed_values():
    preferences = np.array([[0.0, 1.0], [1.0, 0.0]], dtype=np.float32)
    result = {
        "preferences": preferences,
        "bc_weights": np.array([0.5, 0.8]),
        # 2 preferences x 2 episodes x 2 objectives
        "returns": np.array([[[1.0, 4.0], [3.0, 4.0]], [[5.0, 1.0], [3.0, 1.0]]]),
        "lengths": np.array([[1000, 500], [1000, 1000]]),
        "falls": np.array([[False, True], [False, False]]),
        "start_values": np.array([[[1.0, 2.0], [3.0, 2.0]], [[0.0, 0.0], [2.0, 2.0]]]),
        "discounted_returns": np.ones((2, 2, 2)),
    }
    data_returns = np.array([[1.0, 5.0], [4.0, 2.0], [1.0, 1.0]])
    summary = summarise(result, data_returns)
    assert summary["mean_returns"] == [[2.0, 4.0], [4.0, 1.0]]
    assert summary["utility"] == [4.0, 4.0]
    assert summary["data_best_utility"] == [5.0, 4.0]
    assert summary["dominated_by_data"] == [False, True]  # (4, 1) is dominated by (4, 2)
    assert summary["mean_lengths"] == [750.0, 1000.0]
    assert summary["falls"] == [1, 0]
    assert summary["start_values"] == [[2.0, 2.0], [1.0, 1.0]]
    # Hv about the origin: points (2, 4) and (4, 1) cover 2 * 4 + (4 - 2) * 1 = 10; the data (1, 5), (4, 2): 1 * 5
    # + (4 - 1) * 2 = 11.
    assert summary["hypervolume"] == 10.0
    assert summary["data_hypervolume"] == 11.0


def test_episode_openings_by_hand():
    episodes = [
        {"observations": np.array([[1.0], [2.0]]), "actions": np.array([[0.5], [0.1]]),
         "rewards": np.array([[1.0, 2.0], [4.0, 8.0]]), "terminals": np.array([False, True])},
        {"observations": np.array([[3.0]]), "actions": np.array([[-0.5]]),
         "rewards": np.array([[1.0, 1.0]]), "terminals": np.array([False])},
    ]  # fmt: skip
    openings = EpisodeOpenings.of(episodes, gamma=0.5)
    np.testing.assert_array_equal(openings.starts, [[1.0], [3.0]])
    np.testing.assert_array_equal(openings.first_actions, [[0.5], [-0.5]])
    assert openings.falls.tolist() == [True, False]
    np.testing.assert_allclose(openings.discounted_returns, [[1.0 + 0.5 * 4.0, 2.0 + 0.5 * 8.0], [1.0, 1.0]])
