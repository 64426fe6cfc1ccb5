"""Test-wide settings, and the fixtures that many test modules share."""

import os

import pytest
import torch as th

from sb3_prmorl import MODataset, load_dataset
from tests._core_helpers import small_model_file

# The tests' networks are small: one intra-op thread is as fast as two on an idle machine and avoids the
# many-fold slow-down of OpenMP threads competing for shared cores.
th.set_num_threads(1)
# The command line chooses its own thread count unless OMP_NUM_THREADS says one (sb3_prmorl.threads); tests that
# call it must not change the thread count of the whole test session.
os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def embedded_dataset() -> MODataset:
    """The package's embedded MO-HalfCheetah-v2 amateur data (250 trajectories); shared, so never modify it."""
    return load_dataset("embedded")


@pytest.fixture(scope="session")
def small_model_path(tmp_path_factory):
    """A small saved MSE model; tests that craft bad files write their copies elsewhere."""
    return small_model_file(tmp_path_factory.mktemp("model") / "model.zip")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """
    Run the slow tests first. pytest-xdist hands tests to its workers in collection order, so a long test collected
    late keeps one worker busy while the others, done, wait for it.
    """
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
