"""quiet_mujoco_compiler drops MuJoCo's settotalmass notice from fd 2 and passes everything else through."""

import os

import pytest

from sb3_prmorl.envs import quiet_mujoco_compiler


def test_only_the_notice_is_dropped(capfd: pytest.CaptureFixture[str]) -> None:
    with quiet_mujoco_compiler():
        os.write(2, b"WARNING: compiler attribute 'settotalmass' is deprecated and will be removed\n\n")
        os.write(2, b"something else went wrong\n")
        with quiet_mujoco_compiler():  # nested blocks are fine
            os.write(2, b"WARNING: compiler attribute 'settotalmass' is deprecated (again)\n")
    err = capfd.readouterr().err
    assert "settotalmass" not in err
    assert "something else went wrong\n" in err


def test_stderr_restored_after_an_error(capfd: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(RuntimeError), quiet_mujoco_compiler():
        raise RuntimeError("boom")
    os.write(2, b"after\n")
    assert "after" in capfd.readouterr().err
