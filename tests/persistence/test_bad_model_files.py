"""A model file that is damaged, missing, another library's or a newer version's is one clear error, API and CLI."""

from __future__ import annotations

import pytest
from stable_baselines3 import TD3

from sb3_prmorl import PRMORL
from tests._hostile_files import (
    assert_api_error,
    assert_cli_error,
    edit_model_data,
    flip_bytes_in_zip_entry,
    truncated_copy,
)


def newer_version(good, tmp):
    return edit_model_data(good, lambda data: data.update(prmorl_format_version=99), tmp / "newer.zip")


def damaged_weights(good, tmp):
    return flip_bytes_in_zip_entry(good, "policy.pth", tmp / "damaged.zip")


def another_library(good, tmp):
    TD3("MlpPolicy", "Pendulum-v1", policy_kwargs={"net_arch": [8]}).save(tmp / "td3.zip")
    return tmp / "td3.zip"


def text_file(path):
    path.write_text("hello")
    return path


CASES = {
    "another library": (another_library, "td3.zip is not an sb3-prmorl model"),
    "newer version": (newer_version, "newer.zip was saved by a newer sb3-prmorl (model format 99"),
    "truncated zip": (
        lambda good, tmp: truncated_copy(good, tmp / "cut.zip"),
        "cut.zip is not an sb3-prmorl model: not a zip file, or a truncated copy",
    ),
    "damaged bytes": (damaged_weights, "damaged.zip: the model file is corrupt"),
    "not a zip": (lambda good, tmp: text_file(tmp / "notes.zip"), "notes.zip is not an sb3-prmorl model: not a zip"),
    "directory": (lambda good, tmp: tmp, "is a directory, not a model file"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_api_raises_one_value_error(case, small_model_path, tmp_path):
    make, expected = CASES[case]
    assert_api_error(PRMORL.load, make(small_model_path, tmp_path), ValueError, expected)


@pytest.mark.parametrize("case", list(CASES))
def test_cli_prints_one_line_and_exits_2(case, small_model_path, tmp_path, capsys):
    make, expected = CASES[case]
    path = str(make(small_model_path, tmp_path))
    assert_cli_error(capsys, ["evaluate", path], expected)
    assert_cli_error(capsys, ["adapt", path], expected)


def test_missing_file(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match="missing.zip: no such model file"):
        PRMORL.load(tmp_path / "missing.zip")
    assert_cli_error(capsys, ["evaluate", str(tmp_path / "missing.zip")], "missing.zip: no such model file")


def test_the_good_file_loads(small_model_path):
    assert PRMORL.load(small_model_path).n_objectives == 2
