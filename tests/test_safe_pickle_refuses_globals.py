"""The restricted unpickler loads numpy data and refuses every other global without running it."""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest

from sb3_prmorl.safe_pickle import UnsafePickleError, load_pickle, loads_pickle


class _RunsCommand:
    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_malicious_pickle_is_refused_and_nothing_runs(tmp_path):
    marker = tmp_path / "ran"
    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps([{"observations": np.zeros(2)}, _RunsCommand(str(marker))]))
    with pytest.raises(UnsafePickleError) as error:
        load_pickle(path)
    message = str(error.value)
    assert str(path) in message
    assert "system" in message and ("posix" in message or "os" in message)
    assert not marker.exists()


def test_other_classes_are_refused():
    data = pickle.dumps({"x": pytest.raises})
    with pytest.raises(UnsafePickleError, match="raises"):
        loads_pickle(data, source="mem")


@pytest.mark.parametrize("protocol", [2, 3, 4, 5])
def test_numpy_arrays_scalars_and_containers_load(protocol):
    original = [
        {
            "a": np.arange(6, dtype=np.float32).reshape(2, 3),
            "b": np.array([True, False]),
            "c": np.float64(1.5),
            "d": (np.int64(3), {1, 2}, b"raw"),
            "e": np.array([1, 2], dtype=">i4"),
        }
    ]
    loaded = loads_pickle(pickle.dumps(original, protocol=protocol))
    np.testing.assert_array_equal(loaded[0]["a"], original[0]["a"])
    assert loaded[0]["a"].dtype == np.float32
    np.testing.assert_array_equal(loaded[0]["b"], original[0]["b"])
    assert loaded[0]["c"] == 1.5 and loaded[0]["d"] == (3, {1, 2}, b"raw")
    np.testing.assert_array_equal(loaded[0]["e"], [1, 2])


def test_numpy1_module_names_are_mapped():
    # numpy 1 wrote numpy.core.multiarray; GLOBAL opcodes are text, so the old name can be restored exactly.
    data = pickle.dumps(np.arange(3.0), protocol=2).replace(b"numpy._core.multiarray", b"numpy.core.multiarray")
    assert b"numpy.core.multiarray" in data
    np.testing.assert_array_equal(loads_pickle(data), [0.0, 1.0, 2.0])


def test_corrupt_pickle_names_the_source():
    with pytest.raises(pickle.UnpicklingError, match="broken.pkl"):
        loads_pickle(pickle.dumps([1, 2, 3])[:-3], source="broken.pkl")
