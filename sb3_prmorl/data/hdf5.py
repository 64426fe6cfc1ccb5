"""The project's own HDF5 dataset file: one group of flat arrays plus versioned attributes.

Layout (format version 1)::

    /                       attributes: format = "sb3-prmorl", format_version = 1,
                            env_id (str, "" if unknown), metadata (JSON text), library_version
    /observations           float32 (N, obs_dim)
    /actions                float32 (N, act_dim)
    /rewards                float32 (N, n_objectives)
    /next_observations      float32 (N, obs_dim), or, where every trajectory's next observations are its
                            observations shifted by one (collected data), only
    /next_observations_last float32 (n_trajectories, obs_dim), with the attribute
                            next_observations_layout = "shifted" (about 40% smaller files)
    /terminals              bool (N,)      true terminal states only
    /timeouts               bool (N,)      time-limit ends
    /trajectory_lengths     int64 (n_trajectories,)
    /action_low, /action_high   float32 (act_dim,)
    /behaviour_preferences  float32 (n_trajectories, n_objectives), only where known
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from sb3_prmorl._io import atomic_path
from sb3_prmorl.data.dataset import DatasetError, MODataset
from sb3_prmorl.version import __version__

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "attr_text",
    "compression_options",
    "load_hdf5",
    "metadata_to_json",
    "open_hdf5",
    "read_array",
    "save_dataset",
]

FORMAT_NAME = "sb3-prmorl"
FORMAT_VERSION = 1

_REQUIRED = (
    "observations",
    "actions",
    "rewards",
    "terminals",
    "timeouts",
    "trajectory_lengths",
)
_OPTIONAL = ("action_low", "action_high", "behaviour_preferences")


def save_dataset(
    dataset: MODataset,
    path: str | os.PathLike[str],
    compression: str | None = "gzip",
    compression_level: int = 4,
) -> Path:
    """
    Write a dataset to the project's HDF5 format, atomically (a temporary file, then a rename).

    :param dataset: the dataset (validated before writing)
    :param path: the file to write (conventionally ``.h5``)
    :param compression: ``"gzip"``, ``"lzf"`` or ``None``
    :param compression_level: gzip level 0-9 (ignored for other compressions)
    :return: the path written
    """
    options = compression_options(compression, compression_level)
    dataset.validate(source=f"dataset to write to {os.fspath(path)}")
    metadata_json = metadata_to_json(dataset.metadata)
    arrays = {
        "observations": dataset.observations,
        "actions": dataset.actions,
        "rewards": dataset.rewards,
        "terminals": dataset.terminals,
        "timeouts": dataset.timeouts,
        "trajectory_lengths": dataset.trajectory_lengths,
        "action_low": dataset.action_low,
        "action_high": dataset.action_high,
    }
    if dataset.behaviour_preferences is not None:
        arrays["behaviour_preferences"] = dataset.behaviour_preferences
    shifted = _next_observations_are_shifted(dataset)
    if shifted:
        arrays["next_observations_last"] = dataset.next_observations[np.cumsum(dataset.trajectory_lengths) - 1]
    else:
        arrays["next_observations"] = dataset.next_observations
    with atomic_path(path) as temporary, h5py.File(temporary, "w") as file:
        file.attrs["format"] = FORMAT_NAME
        file.attrs["format_version"] = FORMAT_VERSION
        file.attrs["env_id"] = dataset.env_id or ""
        file.attrs["metadata"] = metadata_json
        file.attrs["library_version"] = __version__
        file.attrs["next_observations_layout"] = "shifted" if shifted else "full"
        for key, array in arrays.items():
            file.create_dataset(key, data=array, **(options if array.size > 1 else {}))
    return Path(path)


def load_hdf5(path: str | os.PathLike[str], n_objectives: int | None = None) -> MODataset:
    """
    Read and validate a dataset written by :func:`save_dataset`.

    :param path: the file
    :param n_objectives: the number of objectives expected (the environment's), if known
    :raises DatasetError: naming the file, the key and the problem
    """
    source = os.fspath(path)
    with open_hdf5(path) as file:
        name = attr_text(file.attrs.get("format", ""))
        if name != FORMAT_NAME:
            raise DatasetError(f"{source}: attribute 'format' is {name!r}, expected {FORMAT_NAME!r}")
        version = int(file.attrs.get("format_version", -1))
        if version != FORMAT_VERSION:
            raise DatasetError(
                f"{source}: attribute 'format_version' is {version}; this library reads version {FORMAT_VERSION}"
            )
        for key in _REQUIRED:
            if key not in file:
                raise DatasetError(f"{source}: missing key '{key}'")
        layout = attr_text(file.attrs.get("next_observations_layout", "full"))
        next_key = {"full": "next_observations", "shifted": "next_observations_last"}.get(layout)
        if next_key is None:
            raise DatasetError(f"{source}: attribute 'next_observations_layout' is {layout!r}, not 'full' or 'shifted'")
        if next_key not in file:
            raise DatasetError(f"{source}: missing key '{next_key}'")
        arrays = {key: read_array(file, key, source) for key in (*_REQUIRED, *_OPTIONAL, next_key) if key in file}
        env_id = attr_text(file.attrs.get("env_id", "")) or None
        try:
            metadata = json.loads(attr_text(file.attrs.get("metadata", "{}")))
        except json.JSONDecodeError as error:
            raise DatasetError(f"{source}: attribute 'metadata' is not valid JSON ({error})") from error
    if layout == "shifted":
        arrays["next_observations"] = _unshift(
            source, arrays["observations"], arrays["next_observations_last"], arrays["trajectory_lengths"]
        )
    dataset = MODataset(
        observations=arrays["observations"],
        actions=arrays["actions"],
        rewards=arrays["rewards"],
        next_observations=arrays["next_observations"],
        terminals=arrays["terminals"],
        timeouts=arrays["timeouts"],
        trajectory_lengths=arrays["trajectory_lengths"],
        behaviour_preferences=arrays.get("behaviour_preferences"),
        env_id=env_id,
        action_low=arrays.get("action_low"),
        action_high=arrays.get("action_high"),
        metadata=metadata,
    )
    dataset.validate(source, n_objectives=n_objectives)
    return dataset


def _next_observations_are_shifted(dataset: MODataset) -> bool:
    """Whether each trajectory's next observations are its observations one step on (then one row suffices)."""
    same = np.all(dataset.next_observations[:-1] == dataset.observations[1:], axis=1)
    inner = np.ones(dataset.n_transitions - 1, dtype=bool)
    inner[np.cumsum(dataset.trajectory_lengths)[:-1] - 1] = False
    return bool(np.all(same[inner]))


def _unshift(source: str, observations: np.ndarray, last: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Rebuild ``next_observations`` from the observations and each trajectory's last next observation."""
    lengths = np.asarray(lengths, dtype=np.int64).reshape(-1)
    if last.ndim != 2 or last.shape != (len(lengths), observations.shape[1]) or lengths.sum() != len(observations):
        raise DatasetError(
            f"{source}: 'next_observations_last' has shape {last.shape}, expected ({len(lengths)}, "
            f"{observations.shape[1]}) with trajectory lengths summing to {len(observations)}"
        )
    next_observations = np.empty_like(observations)
    next_observations[:-1] = observations[1:]
    next_observations[np.cumsum(lengths) - 1] = last
    return next_observations


def compression_options(compression: str | None, compression_level: int = 4) -> dict[str, Any]:
    """
    Keyword arguments of ``h5py.Group.create_dataset`` for a compression.

    :param compression: ``"gzip"``, ``"lzf"`` or ``None``
    :param compression_level: gzip level 0-9 (ignored for other compressions)
    """
    if compression not in ("gzip", "lzf", None):
        raise ValueError(f"compression must be 'gzip', 'lzf' or None, got {compression!r}")
    options: dict[str, Any] = {"compression": compression}
    if compression is not None:
        # Byte shuffling groups the float exponents together and roughly halves gzip's output.
        options["shuffle"] = True
    if compression == "gzip":
        options["compression_opts"] = compression_level
    return options


def metadata_to_json(metadata: dict[str, Any]) -> str:
    """
    Provenance as JSON text (numpy numbers and arrays and paths converted).

    :param metadata: JSON-compatible values, numpy values or paths
    """
    return json.dumps(metadata, sort_keys=True, default=_json_default)


def open_hdf5(path: str | os.PathLike[str]) -> h5py.File:
    """
    Open an HDF5 file for reading.

    :param path: the file
    :raises DatasetError: naming the file when it is missing, a directory, truncated or not HDF5
    """
    source = os.fspath(path)
    if os.path.isdir(path):
        raise DatasetError(f"{source}: is a directory, not an HDF5 file")
    if not os.path.exists(path):
        raise DatasetError(f"{source}: no such file")
    try:
        return h5py.File(path, "r")
    except OSError as error:
        truncated = re.search(r"truncated file: eof = (\d+).*stored_eof = (\d+)", str(error))
        if truncated:
            raise DatasetError(
                f"{source}: the HDF5 file is truncated (it has {truncated[1]} of its {truncated[2]} bytes); "
                f"copy or download it again"
            ) from error
        raise DatasetError(f"{source}: not a readable HDF5 file ({error})") from error


def read_array(file: h5py.File, key: str, source: str) -> np.ndarray:
    """
    Read one array of an open HDF5 file whole.

    Corrupt compressed data show only here, when a chunk fails to decompress (h5py: "filter returned failure
    during read"), not when the file is opened.

    :param file: the open file
    :param key: the array's path in the file
    :param source: the file's name for error messages
    :raises DatasetError: naming the file and the key when the data cannot be read
    """
    try:
        return file[key][()]
    except OSError as error:
        raise DatasetError(f"{source}: key '{key}' cannot be read, the file is corrupt ({error})") from error


def attr_text(value: Any) -> str:
    """An HDF5 string attribute as ``str`` (h5py returns ``bytes`` for some files)."""
    return value.decode() if isinstance(value, bytes) else str(value)


def _json_default(value: Any) -> Any:
    # Provenance often carries numpy numbers and arrays; JSON has no type for them.
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"metadata value of type {type(value).__name__} is not JSON-serialisable")
