"""Loading a model or policy file never runs code from it: crafted pickles are refused, naming file, entry, global."""

from __future__ import annotations

import io
import sys

import numpy as np
import pytest
import torch as th

from sb3_prmorl import PRMORL, MSEPolicy
from sb3_prmorl.safe_pickle import load_policy
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset
from tests._hostile_files import (
    PLANTED_ENV_ID,
    PLANTED_MODULE,
    RunsCommand,
    assert_cli_error,
    edit_model_data,
    planted_module_fixture,  # noqa: F401 (the fixture planted_module)
    rewrite_zip_entry,
    serialized,
)

SYSTEM = r"'(posix|os|nt)\.system'"


class ScriptPolicy(MSEPolicy):
    """A policy class defined outside the package (as in a user's script): not on the allow-list."""


@pytest.mark.parametrize("attribute", ["policy_class", "observation_space", "an_attribute_of_a_later_version"])
def test_crafted_attribute_is_refused_and_does_not_run(attribute, small_model_path, tmp_path, capsys):
    marker = tmp_path / "ran"
    crafted = edit_model_data(
        small_model_path,
        lambda data: data.update({attribute: serialized(RunsCommand(marker))}),
        tmp_path / "crafted.zip",
    )
    with pytest.raises(ValueError, match=rf"crafted.zip, entry 'data', attribute '{attribute}': refusing .*{SYSTEM}"):
        PRMORL.load(crafted)
    with pytest.raises(ValueError, match="allow_pickle=True"):
        PRMORL.load(io.BytesIO(crafted.read_bytes()))  # an open file is checked the same way
    assert_cli_error(capsys, ["evaluate", str(crafted)], "crafted.zip", f"attribute '{attribute}'", "system")
    assert not marker.exists()


@pytest.mark.parametrize("saved", ["text", "pickled"])
def test_a_saved_env_is_refused_and_not_made(saved, small_model_path, tmp_path, planted_module):
    # SB3 never saves the env; its load would make an env of a saved id, importing the id's module.
    env = PLANTED_ENV_ID if saved == "text" else serialized(PLANTED_ENV_ID)
    crafted = edit_model_data(small_model_path, lambda data: data.update(env=env), tmp_path / "crafted.zip")
    with pytest.raises(ValueError, match=r"crafted.zip: its 'data' entry holds an 'env'"):
        PRMORL.load(crafted)
    assert not planted_module.exists() and PLANTED_MODULE not in sys.modules


def test_a_replaced_attribute_is_not_read(small_model_path, tmp_path):
    marker = tmp_path / "ran"
    crafted = edit_model_data(
        small_model_path, lambda data: data.update(notes=serialized(RunsCommand(marker))), tmp_path / "crafted.zip"
    )
    assert PRMORL.load(crafted, custom_objects={"notes": "replaced"}).notes == "replaced"
    assert not marker.exists()


def test_crafted_tensor_entry_is_refused_and_does_not_run(small_model_path, tmp_path, capsys):
    marker = tmp_path / "ran"

    def payload(_: bytes) -> bytes:
        buffer = io.BytesIO()
        th.save({"weight": th.zeros(2), "hook": RunsCommand(marker)}, buffer)
        return buffer.getvalue()

    crafted = rewrite_zip_entry(small_model_path, "policy.pth", payload, tmp_path / "crafted.zip")
    with pytest.raises(ValueError, match=rf"crafted.zip, entry 'policy.pth': refusing to load the global {SYSTEM}"):
        PRMORL.load(crafted)
    assert_cli_error(capsys, ["adapt", str(crafted)], "crafted.zip, entry 'policy.pth'", "system")
    assert not marker.exists()


def test_class_outside_the_package_needs_allow_pickle(tmp_path):
    dataset = tradeoff_dataset(50)
    model = PRMORL(ScriptPolicy, dataset=dataset, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    model.save(tmp_path / "script.zip")
    with pytest.raises(ValueError, match=r"attribute 'policy_class': .*ScriptPolicy"):
        PRMORL.load(tmp_path / "script.zip")
    loaded = PRMORL.load(tmp_path / "script.zip", allow_pickle=True)
    assert type(loaded.policy) is ScriptPolicy
    preference = np.array([0.3, 0.7])
    np.testing.assert_array_equal(
        loaded.predict(dataset.observations[:4], preference)[0], model.predict(dataset.observations[:4], preference)[0]
    )


def test_crafted_policy_file_is_refused_and_does_not_run(tmp_path):
    marker = tmp_path / "ran"
    model = PRMORL("MSEPolicy", dataset=tradeoff_dataset(50), seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    data = {**model.policy._get_constructor_parameters(), "lr_schedule": RunsCommand(marker)}
    th.save({"state_dict": model.policy.state_dict(), "data": data}, tmp_path / "policy.pt")
    with pytest.raises(ValueError, match=rf"policy.pt: refusing to load the global {SYSTEM}"):
        load_policy(MSEPolicy, tmp_path / "policy.pt")
    # The policy classes' own load (SB3's name for it) is the same safe path.
    with pytest.raises(ValueError, match=rf"policy.pt: refusing to load the global {SYSTEM}"):
        MSEPolicy.load(tmp_path / "policy.pt")
    assert not marker.exists()
