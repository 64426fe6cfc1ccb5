"""``--env`` reaches the dataset loader: a D4RL-style file that names no env takes its step length from it."""

from sb3_prmorl import PRMORL
from sb3_prmorl.cli import main
from tests._data_helpers import random_halfcheetah_d4rl


def test_d4rl_file_without_dt_trains_with_env(tmp_path, capsys):
    # Neither the file's name nor an attribute tells the body, so dt comes from --env or nowhere.
    path = random_halfcheetah_d4rl(tmp_path / "mydata.hdf5", n=40, episode_length=20, with_next_observations=False)
    args = ["--no-progress", "train", "--dataset", str(path), "--steps", "2", "--batch-size", "8"]
    assert main([*args, "--output", str(tmp_path / "without")]) == 2
    assert "cannot tell the env's step length dt" in capsys.readouterr().err

    assert main([*args, "--env", "MO-HalfCheetah-v2", "--output", str(tmp_path / "run")]) == 0
    assert PRMORL.load(tmp_path / "run" / "model.zip").env_id == "MO-HalfCheetah-v2"
    assert main(["info", str(path), "--env", "MO-HalfCheetah-v2"]) == 0
    assert '"n_trajectories": 2' in capsys.readouterr().out
