"""PGMORL's env-parameter pickles load through the PGMORL allow-list, with a plain stand-in class."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sb3_prmorl.safe_pickle import PGMORL_GLOBALS, RunningMeanStd, UnsafePickleError, load_pickle
from tests._data_helpers import PGMORL_ROOT, write_running_mean_std_pickle

SHARED = PGMORL_ROOT / "HalfCheetah-v2" / "EP_env_params_0.pkl"


def _baselines_style_pickle(tmp_path: Path) -> Path:
    shapes = {"ob_rms": (4,), "ret_rms": (), "obj_rms": (2,)}
    stats = {key: (np.full(shape, 0.5), np.full(shape, 2.0), 10.0) for key, shape in shapes.items()}
    return write_running_mean_std_pickle(tmp_path / "EP_env_params_0.pkl", stats)


def test_running_mean_std_maps_to_the_stand_in(tmp_path):
    path = _baselines_style_pickle(tmp_path)
    params = load_pickle(path, allowed=PGMORL_GLOBALS)
    assert set(params) == {"ob_rms", "ret_rms", "obj_rms"}
    assert isinstance(params["ob_rms"], RunningMeanStd)
    np.testing.assert_array_equal(params["ob_rms"].var, np.full(4, 2.0))
    assert params["obj_rms"].count == 10.0


def test_the_default_allow_list_refuses_the_class(tmp_path):
    path = _baselines_style_pickle(tmp_path)
    with pytest.raises(UnsafePickleError, match="baselines.common.running_mean_std.RunningMeanStd"):
        load_pickle(path)


@pytest.mark.skipif(not SHARED.is_file(), reason="the PGMORL policies are not available here")
def test_the_real_pgmorl_file_loads():
    params = load_pickle(SHARED, allowed=PGMORL_GLOBALS)
    assert params["ob_rms"].mean.shape == (17,)
    assert np.all(params["ob_rms"].var > 0)
