"""One entry point for every dataset source: files of each format, Minari ids and the embedded default."""

from __future__ import annotations

import os
from pathlib import Path

from sb3_prmorl.data.d4morl import load_d4morl
from sb3_prmorl.data.d4rl import D4RL_KEYS, load_d4rl
from sb3_prmorl.data.dataset import DatasetError, MODataset
from sb3_prmorl.data.hdf5 import FORMAT_NAME, attr_text, load_hdf5, open_hdf5
from sb3_prmorl.data.minari import load_minari

__all__ = [
    "EMBEDDED_DATASETS",
    "EMBEDDED_DATASET_FILE",
    "EMBEDDED_DATASET_NAME",
    "detect_format",
    "embedded_dataset_path",
    "env_objective_count",
    "load_dataset",
]

#: The name that :func:`load_dataset` accepts for the D4MORL-style dataset shipped inside the package (besides
#: "embedded").
EMBEDDED_DATASET_NAME = "MO-HalfCheetah-v2-amateur-embedded"
#: Its file in ``sb3_prmorl/resources/``.
EMBEDDED_DATASET_FILE = "MO-HalfCheetah-v2_amateur_uniform_embedded.h5"
#: The datasets shipped inside the package, by the name ``load_dataset("embedded:<name>")`` takes, and their files
#: in ``sb3_prmorl/resources/`` (``benchmarks/make_embedded_dataset.py`` makes them again):
#:
#: - ``d4morl-halfcheetah-amateur`` (also plain ``"embedded"``): 250 amateur ``MO-HalfCheetah-v2`` trajectories of
#:   200 steps collected with the PGMORL policies, many behaviour preferences (the tests and quick examples);
#: - ``mosb-halfcheetah-medium``: 20 ``MOSB-HalfCheetah-v5`` episodes of 1,000 steps rolled out from one SAC
#:   agent at D4RL's medium return, a single behaviour preference (the main job: where imitation is not enough).
EMBEDDED_DATASETS: dict[str, str] = {
    "d4morl-halfcheetah-amateur": EMBEDDED_DATASET_FILE,
    "mosb-halfcheetah-medium": "MOSB-HalfCheetah-v5_medium_embedded.h5",
}
_EMBEDDED_ALIASES = {"embedded": "d4morl-halfcheetah-amateur", EMBEDDED_DATASET_NAME: "d4morl-halfcheetah-amateur"}

_PICKLE_SUFFIXES = (".pkl", ".pickle")
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def embedded_dataset_path(name: str = "d4morl-halfcheetah-amateur") -> Path:
    """
    The file of a dataset shipped inside the package (its provenance is in the file).

    :param name: one of :data:`EMBEDDED_DATASETS`
    :raises ValueError: for an unknown name
    :raises FileNotFoundError: if the package was installed without its resources
    """
    if name not in EMBEDDED_DATASETS:
        raise ValueError(f"no embedded dataset {name!r}; there are {sorted(EMBEDDED_DATASETS)}")
    path = Path(__file__).resolve().parent.parent / "resources" / EMBEDDED_DATASETS[name]
    if not path.is_file():
        raise FileNotFoundError(
            f"the embedded dataset {path} is missing; reinstall sb3-prmorl with its package data, or regenerate it "
            f"with benchmarks/make_embedded_dataset.py"
        )
    return path


def _embedded_name(text: str) -> str | None:
    """The embedded dataset a source names ("embedded", "embedded:<name>" or the old full name), else ``None``."""
    if text in _EMBEDDED_ALIASES:
        return _EMBEDDED_ALIASES[text]
    if text.startswith("embedded:"):
        name = text[len("embedded:") :]
        if name not in EMBEDDED_DATASETS:
            raise DatasetError(f"{text}: no such embedded dataset; there are {sorted(EMBEDDED_DATASETS)}")
        return name
    return None


def detect_format(path: str | os.PathLike[str]) -> str:
    """
    The format of a dataset file, by its content (and extension for pickles).

    :param path: the file
    :return: ``"sb3-prmorl"`` (this project's HDF5), ``"d4rl"`` (D4RL-style HDF5) or ``"d4morl"`` (PEDA pickle)
    :raises DatasetError: naming the file when it is missing, a directory, unreadable or of none of these formats
    """
    source = os.fspath(path)
    if os.path.isdir(path):
        raise DatasetError(f"{source}: is a directory, not a dataset file")
    if not os.path.isfile(path):
        raise DatasetError(f"{source}: no such file")
    with open(path, "rb") as file:
        head = file.read(8)
    if head == _HDF5_SIGNATURE:
        with open_hdf5(path) as file:
            if attr_text(file.attrs.get("format", "")) == FORMAT_NAME:
                return FORMAT_NAME
            if all(key in file for key in D4RL_KEYS):
                return "d4rl"
            keys = sorted(file.keys())
        raise DatasetError(
            f"{source}: an HDF5 file of unknown layout (root keys {keys}): it has neither the attribute "
            f"format='{FORMAT_NAME}' nor the D4RL keys {list(D4RL_KEYS)}"
        )
    # Protocol 2+ pickles start with the PROTO opcode 0x80.
    if Path(path).suffix.lower() in _PICKLE_SUFFIXES or head[:1] == b"\x80":
        return "d4morl"
    raise DatasetError(
        f"{source}: unknown dataset format (expected this project's HDF5, a D4RL-style HDF5 or a D4MORL .pkl)"
    )


def env_objective_count(env_id: str) -> int | None:
    """
    The number of objectives of a registered vector-reward env (the length of its ``reward_space``).

    :param env_id: a Gymnasium id
    :return: the count, or ``None`` where the env is unknown or has no ``reward_space``
    """
    import gymnasium as gym

    from sb3_prmorl.envs import make_env

    if env_id not in gym.registry:
        return None
    env = make_env(env_id)
    try:
        reward_space = getattr(env.unwrapped, "reward_space", None)
        return None if reward_space is None else int(reward_space.shape[0])
    finally:
        env.close()


def load_dataset(
    source: str | os.PathLike[str], env_id: str | None = None, n_objectives: int | None = None
) -> MODataset:
    """
    Load and validate a dataset from any supported source.

    :param source: a file path (this project's ``.h5``, a D4RL-style HDF5, a D4MORL ``.pkl``; the format is
        detected from the content), ``"minari:<dataset id>"`` (the local Minari store), or
        ``"embedded:<name>"`` (a dataset shipped inside the package, :data:`EMBEDDED_DATASETS`; ``"embedded"`` and
        :data:`EMBEDDED_DATASET_NAME` name the D4MORL-style one)
    :param env_id: the environment the data belong to; ``None`` takes the one the source records
    :param n_objectives: the number of objectives expected; ``None`` asks the environment when it is
        registered (a vector-reward env's ``reward_space``)
    :raises DatasetError: naming the source, the key and the problem
    """
    text = os.fspath(source)
    embedded = _embedded_name(text)
    if embedded is not None:
        path: str | os.PathLike[str] = embedded_dataset_path(embedded)
        kind = FORMAT_NAME
    elif text.startswith("minari:"):
        path, kind = text[len("minari:") :], "minari"
    else:
        path, kind = source, detect_format(source)

    if kind == FORMAT_NAME:
        dataset = load_hdf5(path)
    elif kind == "d4rl":
        dataset = load_d4rl(path, env_id=env_id)
    elif kind == "d4morl":
        dataset = load_d4morl(path, env_id=env_id)
    else:
        dataset = load_minari(os.fspath(path), env_id=env_id)
    if env_id is not None:
        dataset.env_id = env_id
    if n_objectives is None and dataset.env_id is not None:
        n_objectives = env_objective_count(dataset.env_id)
    dataset.validate(text, n_objectives=n_objectives)
    return dataset
