"""``--env`` reaches the dataset loader: a D4RL-style file that names no env takes its step length from it."""

import numpy as np

from sb3_prmorl import PRMORL
from sb3_prmorl.cli import main
from sb3_prmorl.data.d4rl import save_d4rl


def test_d4rl_file_without_dt_trains_with_env(tmp_path, capsys):
    rng = np.random.default_rng(0)
    n = 40
    # Neither the file's name nor an attribute tells the body, so dt comes from --env or nowhere.
    path = save_d4rl(
        tmp_path / "mydata.hdf5",
        observations=rng.normal(size=(n, 17)),
        actions=rng.uniform(-1, 1, size=(n, 6)),
        rewards=rng.normal(size=n),
        terminals=np.zeros(n, bool),
        timeouts=np.arange(n) % 20 == 19,
        qpos=rng.normal(size=(n, 9)),
        qvel=rng.normal(size=(n, 9)),
    )
    args = ["--no-progress", "train", "--dataset", str(path), "--steps", "2", "--batch-size", "8"]
    assert main([*args, "--output", str(tmp_path / "without")]) == 2
    assert "cannot tell the env's step length dt" in capsys.readouterr().err

    assert main([*args, "--env", "MO-HalfCheetah-v2", "--output", str(tmp_path / "run")]) == 0
    assert PRMORL.load(tmp_path / "run" / "model.zip").env_id == "MO-HalfCheetah-v2"
    assert main(["info", str(path), "--env", "MO-HalfCheetah-v2"]) == 0
    assert '"n_trajectories": 2' in capsys.readouterr().out
