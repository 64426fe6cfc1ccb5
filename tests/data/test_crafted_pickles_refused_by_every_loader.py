"""Every loader of outside files refuses pickles that evaluate, import, open or run commands, and nothing runs.

Each payload would create a marker file if its globals resolved; each loader must refuse it with an error that names
the file and the payload's first global, before anything of it runs. A file may name this package's classes (a policy
class), but calling one, directly or through what the allow-list lets a file call or rebuild, is refused too.
"""

from __future__ import annotations

import contextlib
import pickle
import subprocess
import sys
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy.random._pickle
import pytest

import sb3_prmorl.policies
from sb3_prmorl import PRMORL, MSEPolicy
from sb3_prmorl.baselines import BCP, MOCQL, MORvS
from sb3_prmorl.baselines.policies import MOCQLPolicy
from sb3_prmorl.data.d4morl import load_d4morl
from sb3_prmorl.data.loading import load_dataset
from sb3_prmorl.data.pgmorl import load_pgmorl_policies
from sb3_prmorl.envs.mujoco_mo import MOHalfCheetahEnv
from sb3_prmorl.rollout import BatchedMOEnv
from sb3_prmorl.safe_pickle import UnsafePickleError, load_policy
from tests._baseline_helpers import make_baseline
from tests._core_helpers import small_model_file
from tests._data_helpers import write_policy_folder
from tests._hostile_files import (
    PLANTED_ENV_ID,
    PLANTED_MODULE,
    Build,
    Call,
    Global,
    New,
    crafted_pickle,
    edit_model_data,
    marker_payloads,
    planted_module_fixture,  # noqa: F401 (the fixture planted_module)
    rewrite_zip_entry,
    serialized_pickle,
    torch_file_bytes,
)

ALGORITHMS = {"PRMORL": PRMORL, "BCP": BCP, "MORvS": MORvS, "MOCQL": MOCQL}
PAYLOADS = list(marker_payloads(Path("marker")))

#: A loader of a crafted file: ``(pickle, tmp_path, model files) -> (the load call, where the error says it is)``.
Loader = Callable[[bytes, Path, dict[str, Path]], tuple[Callable[[], Any], str]]


@pytest.fixture(scope="module")
def model_files(tmp_path_factory) -> dict[str, Path]:
    """A saved model of each algorithm, untrained."""
    folder = tmp_path_factory.mktemp("models")
    files = {"PRMORL": small_model_file(folder / "PRMORL.zip")}
    for name in ("BCP", "MORvS", "MOCQL"):
        make_baseline(name, n_trajectories=50).save(folder / f"{name}.zip")
        files[name] = folder / f"{name}.zip"
    return files


def d4morl_file(load: Callable[[Path], Any]) -> Loader:
    def crafted(blob: bytes, tmp_path: Path, model_files: dict[str, Path]) -> tuple[Callable[[], Any], str]:
        path = tmp_path / "crafted.pkl"
        path.write_bytes(blob)
        return partial(load, path), "crafted.pkl: refusing"

    return crafted


def pgmorl_env_params(blob: bytes, tmp_path: Path, model_files: dict[str, Path]) -> tuple[Callable[[], Any], str]:
    folder = tmp_path / "HalfCheetah-v2"
    write_policy_folder(folder, n_policies=1, obs_dim=3, act_dim=2)
    (folder / "EP_env_params_0.pkl").write_bytes(blob)
    return partial(load_pgmorl_policies, folder), "EP_env_params_0.pkl: refusing"


def model_attribute(algorithm: str) -> Loader:
    def crafted(blob: bytes, tmp_path: Path, model_files: dict[str, Path]) -> tuple[Callable[[], Any], str]:
        path = edit_model_data(
            model_files[algorithm],
            lambda data: data.update(observation_space=serialized_pickle(blob)),
            tmp_path / "crafted.zip",
        )
        return partial(ALGORITHMS[algorithm].load, path), "crafted.zip, entry 'data', attribute 'observation_space'"

    return crafted


def model_tensor_entry(blob: bytes, tmp_path: Path, model_files: dict[str, Path]) -> tuple[Callable[[], Any], str]:
    path = rewrite_zip_entry(
        model_files["PRMORL"], "policy.pth", lambda _: torch_file_bytes(blob), tmp_path / "crafted.zip"
    )
    return partial(PRMORL.load, path), "crafted.zip, entry 'policy.pth': refusing"


def policy_file(load: Callable[[Path], Any]) -> Loader:
    def crafted(blob: bytes, tmp_path: Path, model_files: dict[str, Path]) -> tuple[Callable[[], Any], str]:
        path = tmp_path / "crafted.pt"
        path.write_bytes(torch_file_bytes(blob))
        return partial(load, path), "crafted.pt: refusing"

    return crafted


BATCHED_ENV = "sb3_prmorl.rollout.BatchedMOEnv"
GENERATOR_CTOR = "numpy.random._pickle.__generator_ctor"
HALF_CHEETAH = "sb3_prmorl.envs.mujoco_mo.MOHalfCheetahEnv"

#: Calls of classes that the model allow-list admits (a file may name them), by the class: each makes its env, which
#: imports the planted module.
CLASS_CALLS = {
    "sb3_prmorl.prmorl.PRMORL": Call("sb3_prmorl.prmorl.PRMORL", ("MSEPolicy", PLANTED_ENV_ID)),
    "sb3_prmorl.baselines.mocql.MOCQL": Call("sb3_prmorl.baselines.mocql.MOCQL", ("MlpPolicy", PLANTED_ENV_ID)),
}

#: Calls of an allowed class through what a model file may call or rebuild: ``(payload, the global refused)``.
INDIRECT_CALLS = {
    "numpy's bit-generator constructor calls the class it is given": (
        Call("numpy.random._pickle.__bit_generator_ctor", (Global(BATCHED_ENV),)),
        BATCHED_ENV,
    ),
    "numpy's generator constructor calls its second argument": (
        Call(GENERATOR_CTOR, (PLANTED_ENV_ID, Global(BATCHED_ENV))),
        BATCHED_ENV,
    ),
    "BUILD sets a function's defaults, then a call uses them": (
        (
            Build(Global(GENERATOR_CTOR), (None, {"__defaults__": (PLANTED_ENV_ID, Global(BATCHED_ENV))})),
            Call(GENERATOR_CTOR),
        ),
        GENERATOR_CTOR,
    ),
    "gymnasium's EzPickle.__setstate__ calls the class with the state's arguments": (
        Build(New(HALF_CHEETAH), {"_ezpickle_args": (), "_ezpickle_kwargs": {}}),
        HALF_CHEETAH,
    ),
}

LOADERS: dict[str, Loader] = {
    "load_d4morl": d4morl_file(load_d4morl),
    "load_dataset": d4morl_file(load_dataset),
    "PGMORL env params": pgmorl_env_params,
    **{f"{name}.load attribute": model_attribute(name) for name in ALGORITHMS},
    "PRMORL.load tensor entry": model_tensor_entry,
    "MSEPolicy.load": policy_file(MSEPolicy.load),
    "MOCQLPolicy.load": policy_file(MOCQLPolicy.load),
    "load_policy": policy_file(partial(load_policy, MSEPolicy)),
}


def torch_name(name: str) -> str:
    """A global as torch's weights-only unpickler names it in its error: a builtin without its module."""
    module, attribute = name.split(".", 1)
    return attribute if module in ("builtins", "__builtin__") else name


def assert_refused(load: Callable[[], Any], where: str, refused_global: str, marker: Path) -> None:
    with pytest.raises(UnsafePickleError) as error:
        load()
    message = str(error.value)
    assert where in message and f"the global '{refused_global}'" in message, message
    assert not marker.exists()


#: The loaders whose allow-list admits this package's classes by rule: model attributes and policy files.
CLASS_LOADERS = [
    *(f"{name}.load attribute" for name in ALGORITHMS),
    "MSEPolicy.load",
    "MOCQLPolicy.load",
    "load_policy",
]


@pytest.mark.parametrize("payload", PAYLOADS)
def test_each_payload_runs_under_plain_pickle(payload, tmp_path):
    """The payloads really run code when nothing stops them, so that their refusal below means something."""
    marker = tmp_path / "ran"
    result = pickle.loads(crafted_pickle(marker_payloads(marker)[payload]))
    if isinstance(result, subprocess.Popen):
        result.wait()
    assert marker.exists()


@pytest.mark.parametrize("payload", PAYLOADS)
@pytest.mark.parametrize("loader", list(LOADERS))
def test_loader_refuses_and_runs_nothing(loader, payload, tmp_path, model_files):
    marker = tmp_path / "ran"
    load, where = LOADERS[loader](crafted_pickle(marker_payloads(marker)[payload]), tmp_path, model_files)
    assert_refused(load, where, torch_name(payload) if loader == "PRMORL.load tensor entry" else payload, marker)


def test_a_class_the_package_imports_is_not_the_packages(monkeypatch, tmp_path, model_files):
    # As if a module of the package did `from subprocess import Popen`: the name resolves in the package's
    # namespace, but the class is not one of the package's own.
    monkeypatch.setattr(sb3_prmorl.policies, "Popen", subprocess.Popen, raising=False)
    marker = tmp_path / "ran"
    blob = crafted_pickle(Call("sb3_prmorl.policies.Popen", (("touch", str(marker)),)))
    load, where = model_attribute("PRMORL")(blob, tmp_path, model_files)
    assert_refused(load, where, "sb3_prmorl.policies.Popen", marker)


@pytest.mark.parametrize("payload", list(CLASS_CALLS))
def test_each_class_call_imports_under_plain_pickle(payload, planted_module):
    with contextlib.suppress(Exception):  # the env id names no env: the import is done when the error comes
        pickle.loads(crafted_pickle(CLASS_CALLS[payload]))
    assert planted_module.exists()


@pytest.mark.parametrize("payload", list(CLASS_CALLS))
@pytest.mark.parametrize("loader", list(LOADERS))
def test_loader_never_calls_an_allowed_class(loader, payload, tmp_path, model_files, planted_module):
    load, where = LOADERS[loader](crafted_pickle(CLASS_CALLS[payload]), tmp_path, model_files)
    assert_refused(load, where, payload, planted_module)
    assert PLANTED_MODULE not in sys.modules


@pytest.fixture
def constructions(monkeypatch) -> list[str]:
    """The constructions of BatchedMOEnv and MOHalfCheetahEnv (recorded, not run) and undone changes to numpy."""
    made: list[str] = []
    for cls in (BatchedMOEnv, MOHalfCheetahEnv):
        monkeypatch.setattr(cls, "__init__", lambda self, *args, **kwargs: made.append(type(self).__name__))
    generator_ctor = getattr(numpy.random._pickle, "__generator_ctor")
    monkeypatch.setattr(generator_ctor, "__defaults__", generator_ctor.__defaults__)
    return made


@pytest.mark.parametrize("payload", list(INDIRECT_CALLS))
@pytest.mark.parametrize("loader", CLASS_LOADERS)
def test_loader_never_calls_an_allowed_class_indirectly(loader, payload, tmp_path, model_files, constructions):
    blob, refused_global = INDIRECT_CALLS[payload]
    load, where = LOADERS[loader](crafted_pickle(blob), tmp_path, model_files)
    assert_refused(load, where, refused_global, tmp_path / "no marker")
    assert constructions == []
