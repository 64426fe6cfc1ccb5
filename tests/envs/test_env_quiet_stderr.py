"""quiet_mujoco_compiler drops MuJoCo's settotalmass notice from fd 2 and passes everything else through."""

import os

import pytest

from sb3_prmorl.envs import make_env, quiet_mujoco_compiler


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


def test_building_halfcheetah_writes_no_mujoco_log(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    # MuJoCo 4 warns about half_cheetah.xml's settotalmass at each compilation, and appends it to MUJOCO_LOG.TXT.
    monkeypatch.chdir(tmp_path)
    make_env("MO-HalfCheetah-v2").close()
    assert list(tmp_path.iterdir()) == []
