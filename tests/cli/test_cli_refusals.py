"""
Bad arguments are refused before anything trains or is written: one line on stderr, exit code 2.

Each test runs the real command in a subprocess, in an empty folder, so that it sees what a user sees: the
output, the exit code and the files left behind (none, not even MuJoCo's log).
"""

from pathlib import Path

import pytest

from sb3_prmorl.data.hdf5 import save_dataset
from sb3_prmorl.envs import MO_ENV_SPECS
from tests._data_helpers import random_dataset
from tests.cli.conftest import run_cli

UNKNOWN_ENV = (
    f"unknown env id 'NoSuchEnv-v0': Gymnasium has no such id (this package registers {', '.join(MO_ENV_SPECS)})"
)
SWIMMER = "env MO-Swimmer-v2 has observation shape (8,) but the {}'s observations have shape (17,)"


def assert_refused(cwd: Path, args: list[str], message: str) -> None:
    """The command exits with code 2, says ``sb3-prmorl COMMAND: error: MESSAGE`` alone, and writes nothing."""
    completed = run_cli(cwd, *args)
    assert completed.returncode == 2, completed
    assert completed.stderr.splitlines() == [f"sb3-prmorl {args[0]}: error: {message}"], completed.stderr
    assert completed.stdout == ""
    assert list(cwd.iterdir()) == []


@pytest.mark.parametrize("steps", ["-5", "0", "abc"])
def test_train_refuses_steps_that_are_not_positive(tmp_path, dataset_file, steps):
    args = ["train", "--dataset", dataset_file, "--steps", steps, "--output", "run"]
    assert_refused(tmp_path, args, f"argument --steps: invalid positive int value: '{steps}'")


def test_train_refuses_an_unknown_env(tmp_path, dataset_file):
    args = ["train", "--dataset", dataset_file, "--env", "NoSuchEnv-v0", "--steps", "10", "--output", "run"]
    assert_refused(tmp_path, args, UNKNOWN_ENV)


def test_train_refuses_an_env_of_other_shapes(tmp_path, dataset_file):
    args = ["train", "--dataset", dataset_file, "--env", "MO-Swimmer-v2", "--evaluate", "--output", "run"]
    assert_refused(tmp_path, args, SWIMMER.format("dataset"))


def test_train_refuses_a_bc_weight_beyond_one(tmp_path, dataset_file):
    args = ["train", "--dataset", dataset_file, "--bc-weight", "2", "--evaluate", "--output", "run"]
    assert_refused(tmp_path, args, "argument --bc-weight: invalid float in [0, 1] value: '2'")


def test_train_refuses_zero_episodes(tmp_path, dataset_file):
    args = ["train", "--dataset", dataset_file, "--episodes", "0", "--evaluate", "--output", "run"]
    assert_refused(tmp_path, args, "argument --episodes: invalid positive int value: '0'")


def test_train_evaluate_refuses_data_without_an_env_before_training(tmp_path, tmp_path_factory):
    dataset = random_dataset()
    dataset.env_id = None
    path = save_dataset(dataset, tmp_path_factory.mktemp("data") / "no_env.h5")
    args = ["train", "--dataset", str(path), "--steps", "1", "--evaluate", "--output", "run"]
    assert_refused(tmp_path, args, "the dataset names no env id: pass --env to evaluate")


def test_evaluate_refuses_an_env_of_other_shapes(tmp_path, model_file):
    args = ["evaluate", model_file, "--env", "MO-Swimmer-v2", "--output", "front"]
    assert_refused(tmp_path, args, SWIMMER.format("model"))


def test_evaluate_refuses_an_unknown_env(tmp_path, model_file):
    assert_refused(tmp_path, ["evaluate", model_file, "--env", "NoSuchEnv-v0", "--output", "front"], UNKNOWN_ENV)


def test_adapt_refuses_an_env_of_other_shapes(tmp_path, model_file):
    before = Path(model_file).read_bytes()
    args = ["adapt", model_file, "--env", "MO-Swimmer-v2", "--output", "adapted.zip"]
    assert_refused(tmp_path, args, SWIMMER.format("model"))
    assert Path(model_file).read_bytes() == before


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["evaluate", "model.zip", "--divisions", "0"], "argument --divisions: invalid positive int value: '0'"),
        (["adapt", "model.zip", "--iterations", "0"], "argument --iterations: invalid positive int value: '0'"),
        (
            ["collect", "--pgmorl", "p", "--output", "d.h5", "--n-trajectories", "-1"],
            "argument --n-trajectories: invalid positive int value: '-1'",
        ),
    ],
)
def test_other_commands_refuse_bad_numbers(tmp_path, args, message):
    assert_refused(tmp_path, args, message)
