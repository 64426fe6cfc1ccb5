"""Model files: the checks and the safe reading of the zips that :meth:`OfflineMOAlgorithm.save` writes.

SB3 saves a model as a zip of a ``data`` JSON entry (pickled attributes inside as base64) and ``.pth`` torch
entries. Before SB3's loader sees a file, :func:`read_model_file` checks that it is a whole zip of this package,
of the loading class and of a format version it reads, decodes the pickled attributes with the restricted
unpickler of :mod:`sb3_prmorl.safe_pickle` and checks that the torch entries hold only tensors; nothing in
the file is run.
"""

from __future__ import annotations

import base64
import io
import json
import pathlib
import pickle
import re
import struct
import zipfile
import zlib
from typing import Any

import torch as th

from sb3_prmorl.safe_pickle import UnsafePickleError, loads_pickle, model_global

#: Written into every saved model, so that ``load`` can tell one of our files from any other zip. Versions: 2 added
#: PRMORL's ``preference_input``, 3 MO-CQL's ``use_bf16``, 4 PRMORL's settings chosen from the data (each algorithm's
#: ``_upgrade_loaded`` fills older files in).
MODEL_FORMAT_VERSION = 4


def read_model_file(
    path: str | pathlib.Path | io.BufferedIOBase,
    class_name: str,
    allow_pickle: bool = False,
    replaced: set[str] | frozenset[str] = frozenset(),
) -> tuple[pathlib.Path | io.BytesIO, dict[str, Any]]:
    """
    Check that ``path`` is a model file of the class ``class_name`` and of a version this package reads, and read
    what SB3 would unpickle.

    :param path: the file, or an open binary file
    :param class_name: the algorithm class that loads it (``PRMORL``, ``BCP``, ...)
    :param allow_pickle: leave the pickled attributes to SB3's cloudpickle (and the tensor entries unchecked)
    :param replaced: attributes that the caller replaces (``custom_objects``): not read from the file
    :return: what to give SB3's loader (the path, or the bytes of an open file) and the saved attributes
        decoded with the restricted unpickler (empty with ``allow_pickle``), to pass as its ``custom_objects``
    :raises FileNotFoundError: when there is no such file
    :raises ValueError: naming the file, the entry and the problem
    """
    if isinstance(path, (str, pathlib.Path)):
        file = pathlib.Path(path)
        if not file.exists() and file.with_suffix(".zip").exists():
            file = file.with_suffix(".zip")
        if file.is_dir():
            raise ValueError(f"{file}: is a directory, not a model file")
        if not file.exists():
            raise FileNotFoundError(f"{path}: no such model file")
        name, content = str(file), file.read_bytes()
        source: pathlib.Path | io.BytesIO = file
    else:
        name, content = getattr(path, "name", "<model file>"), path.read()
        source = io.BytesIO(content)
    if not _is_whole_zip(content):
        raise ValueError(f"{name} is not an sb3-prmorl model: not a zip file, or a truncated copy of one")
    try:
        with zipfile.ZipFile(io.BytesIO(content)) as archive:
            if "data" not in archive.namelist():
                raise ValueError(f"{name} is not an sb3-prmorl model: it has no 'data' entry")
            data = json.loads(archive.read("data"))
            if not isinstance(data, dict):
                raise ValueError(f"{name}: its 'data' entry is not a JSON object")
            check_model_data(name, data, class_name)
            if allow_pickle:
                return source, {}
            for entry in archive.namelist():
                if entry.endswith(".pth"):
                    _check_tensor_entry(name, entry, archive.read(entry))
    except (zipfile.BadZipFile, zlib.error, EOFError) as error:
        raise ValueError(f"{name}: the model file is corrupt ({error})") from error
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"{name}: its 'data' entry is not valid JSON ({error})") from error
    return source, {
        key: _decode_attribute(name, key, value)
        for key, value in data.items()
        if _is_pickled(value) and key not in replaced
    }


def check_model_data(name: str, data: dict[str, Any], class_name: str) -> None:
    """
    Refuse the saved attributes of another library, another class or a newer version, or with an env.

    :param name: the file, for the messages
    :param data: the JSON object of the file's ``data`` entry
    :param class_name: the algorithm class that loads it
    :raises ValueError: naming the file and the problem
    """
    if "prmorl_format_version" not in data:
        raise ValueError(f"{name} is not an sb3-prmorl model (an SB3 model of another algorithm?)")
    saved_class = data.get("algorithm_name")
    if saved_class != class_name:
        raise ValueError(f"{name} holds a {saved_class} model, not a {class_name} one: load it with {saved_class}.load")
    version = data["prmorl_format_version"]
    if not isinstance(version, int) or version > MODEL_FORMAT_VERSION:
        raise ValueError(
            f"{name} was saved by a newer sb3-prmorl (model format {version}, this version reads up to "
            f"{MODEL_FORMAT_VERSION})"
        )
    if "env" in data:
        # SB3 never saves the env, and its load makes an env of a saved id: gymnasium imports the id's module.
        raise ValueError(f"{name}: its 'data' entry holds an 'env', which no saved model has; refusing to make it")


def _is_whole_zip(content: bytes) -> bool:
    """
    Whether ``content`` ends with a zip's end-of-central-directory record. (``zipfile.is_zipfile`` also accepts
    the first part of a truncated model file: the torch entries inside are zips of their own.)
    """
    signature, record_size = b"PK\x05\x06", 22
    start = content.rfind(signature, max(0, len(content) - record_size - 0xFFFF))
    if start < 0 or len(content) - start < record_size:
        return False
    (comment_length,) = struct.unpack("<H", content[start + 20 : start + 22])
    return start + record_size + comment_length == len(content)


def _is_pickled(value: Any) -> bool:
    """Whether a value of SB3's ``data`` JSON is a pickled attribute (``{":serialized:": base64, ...}``)."""
    return isinstance(value, dict) and ":serialized:" in value


def _decode_attribute(name: str, key: str, value: dict[str, Any]) -> Any:
    """Unpickle one saved attribute with the restricted unpickler."""
    where = f"{name}, entry 'data', attribute '{key}'"
    try:
        blob = base64.b64decode(value[":serialized:"].encode(), validate=True)
    except (AttributeError, ValueError) as error:
        raise ValueError(f"{where}: not base64 text ({error})") from error
    try:
        return loads_pickle(blob, source=where, allowed=model_global)
    except UnsafePickleError as error:
        raise UnsafePickleError(f"{error}. Only for a file you trust: load(..., allow_pickle=True)") from None
    except pickle.UnpicklingError as error:
        raise ValueError(str(error)) from error


def _check_tensor_entry(name: str, entry: str, content: bytes) -> None:
    """Check that a ``.pth`` entry holds only tensors and plain containers (``torch.load(weights_only=True)``)."""
    try:
        th.load(io.BytesIO(content), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as error:
        refused = re.search(r"GLOBAL ([\w.]+)", str(error))
        what = f"the global '{refused[1]}'" if refused else "its content"
        raise UnsafePickleError(
            f"{name}, entry '{entry}': refusing to load {what}: a tensor entry holds only tensors and plain "
            f"containers; nothing was run"
        ) from None
    except (RuntimeError, EOFError) as error:
        raise ValueError(f"{name}, entry '{entry}': not a readable torch file ({error})") from error
