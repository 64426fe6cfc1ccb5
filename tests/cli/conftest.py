"""Fixtures of the command-line tests: a tiny HalfCheetah dataset file, and the real command run in a subprocess."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sb3_prmorl import MODataset
from sb3_prmorl.data.hdf5 import save_dataset
from sb3_prmorl.rollout import run_episodes


@pytest.fixture(scope="session")
def dataset_file(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Six random 15-step MO-HalfCheetah-v2 episodes in this project's HDF5 format."""
    rng = np.random.default_rng(0)
    batch = run_episodes(
        "MO-HalfCheetah-v2", lambda o, i: rng.uniform(-1, 1, (len(o), 6)), seeds=range(6), max_steps=15, record=True
    )
    dataset = MODataset.from_trajectories(batch.trajectories, env_id="MO-HalfCheetah-v2")
    return str(save_dataset(dataset, tmp_path_factory.mktemp("data") / "tiny.h5"))


def run_cli(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """``python -m sb3_prmorl --no-progress ARGS`` in ``cwd``, as a user runs it."""
    command = [sys.executable, "-m", "sb3_prmorl", "--no-progress", *args]
    return subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=300, check=False)


@pytest.fixture(scope="session")
def model_file(dataset_file: str, tmp_path_factory: pytest.TempPathFactory) -> str:
    """An MSE model trained for two steps on :func:`dataset_file` (MO-HalfCheetah-v2: 17 observations, 6 actions)."""
    from sb3_prmorl.cli import main

    run = tmp_path_factory.mktemp("run")
    args = ["--no-progress", "train", "--dataset", dataset_file, "--steps", "2", "--batch-size", "8"]
    assert main([*args, "--output", str(run)]) == 0
    return str(run / "model.zip")
