"""A run leaves nothing in the user's folder but its output: no MUJOCO_LOG.TXT of compiler notices."""

from tests.cli.conftest import run_cli


def test_train_with_an_env_leaves_no_mujoco_log(dataset_file, tmp_path):
    # --env makes the command build the env (to check its spaces), which compiles half_cheetah.xml.
    args = ["train", "--dataset", dataset_file, "--env", "MO-HalfCheetah-v2", "--steps", "2", "--batch-size", "8"]
    completed = run_cli(tmp_path, *args, "--output", "run")
    assert completed.returncode == 0, completed.stderr
    assert "settotalmass" not in completed.stderr
    assert sorted(path.name for path in tmp_path.iterdir()) == ["run"]
    assert sorted(path.name for path in (tmp_path / "run").iterdir()) == ["model.zip", "progress.csv"]
