"""D4MORL pickles: a round trip, and the 500-step 'terminal' of the original files read as a timeout."""

from __future__ import annotations

import pickle

import numpy as np

from sb3_prmorl.data.d4morl import env_id_from_d4morl_name, load_d4morl, save_d4morl
from tests._data_helpers import assert_same_data, random_dataset


def test_round_trip(tmp_path):
    dataset = random_dataset(lengths=(4, 6, 2, 5), ends=("terminal", "timeout", "none", "timeout"))
    path = save_d4morl(dataset, tmp_path / "MO-Toy-v0_4_amateur_uniform.pkl")
    loaded = load_d4morl(path)
    assert_same_data(dataset, loaded)
    assert loaded.env_id == "MO-Toy-v0"
    with open(path, "rb") as file:
        raw = pickle.load(file)  # our own file, written just above
    assert raw[1]["terminals"][-1]  # PEDA's convention: the time-limit end is also marked terminal
    assert raw[1]["preference"].shape == (6, 2)


def _peda_trajectory(length: int, terminal_at_end: bool, rng: np.random.Generator) -> dict[str, np.ndarray]:
    terminals = np.zeros(length, dtype=bool)
    terminals[-1] = terminal_at_end
    return {
        "observations": rng.normal(size=(length, 3)),
        "next_observations": rng.normal(size=(length, 3)),
        "actions": rng.uniform(-1, 1, size=(length, 2)),
        "raw_rewards": rng.uniform(size=(length, 2)),
        "preference": np.tile([0.3, 0.7], (length, 1)),
        "terminals": terminals,
    }


def test_terminal_at_the_episode_limit_is_a_timeout(tmp_path):
    rng = np.random.default_rng(0)
    trajectories = [_peda_trajectory(500, True, rng), _peda_trajectory(120, True, rng), _peda_trajectory(9, False, rng)]
    path = tmp_path / "MO-HalfCheetah-v2_3_expert_uniform.pkl"
    path.write_bytes(pickle.dumps(trajectories))
    dataset = load_d4morl(path)
    ends = np.cumsum(dataset.trajectory_lengths) - 1
    assert dataset.timeouts[ends].tolist() == [True, False, False]
    assert dataset.terminals[ends].tolist() == [False, True, False]
    np.testing.assert_allclose(dataset.behaviour_preferences, [[0.3, 0.7]] * 3, rtol=1e-6)
    np.testing.assert_allclose(dataset.rewards[:500], trajectories[0]["raw_rewards"], rtol=1e-6)
    assert dataset.env_id == "MO-HalfCheetah-v2"


def test_env_id_from_file_name():
    assert env_id_from_d4morl_name("/x/MO-Swimmer-v2_50000_amateur_uniform.pkl") == "MO-Swimmer-v2"
    assert env_id_from_d4morl_name("data.pkl") is None
