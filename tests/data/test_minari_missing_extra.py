"""Without minari installed, reading a Minari dataset says which extra to install."""

from __future__ import annotations

import sys

import pytest

from sb3_prmorl.data.loading import load_dataset


def test_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "minari", None)  # makes `import minari` fail
    with pytest.raises(ImportError, match=r"pip install sb3-prmorl\[minari\]"):
        load_dataset("minari:mujoco/halfcheetah/medium-v0")
