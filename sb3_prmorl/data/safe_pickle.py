"""A restricted unpickler for data files from outside (D4MORL datasets, PGMORL environment parameters).

``pickle.load`` runs whatever a file names, so a pickle from the internet can execute code. The unpickler
here resolves only an allow-list of globals (what numpy needs to rebuild arrays, scalars and dtypes, and a
few builtin containers) and refuses any other global *before* importing or calling it, with an error that
names the file and the global. Containers that pickle encodes as opcodes (dict, list, tuple, str, bytes,
numbers, booleans, None) need no global and always load.
"""

from __future__ import annotations

import _compat_pickle
import importlib
import io
import os
import pickle
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = [
    "NUMPY_GLOBALS",
    "PGMORL_GLOBALS",
    "RunningMeanStd",
    "UnsafePickleError",
    "load_pickle",
    "loads_pickle",
]

# numpy 2 moved numpy.core to numpy._core; pickles written by numpy 1 name the old module.
_NUMPY_CORE = "numpy._core" if int(np.__version__.split(".")[0]) >= 2 else "numpy.core"


class UnsafePickleError(pickle.UnpicklingError):
    """A pickle that names a global outside the allow-list (nothing of it was run)."""


class RunningMeanStd:
    """
    Plain stand-in for ``baselines.common.running_mean_std.RunningMeanStd`` (observation statistics of a
    PGMORL policy). It only holds data: ``mean``, ``var`` and ``count``.
    """

    mean: np.ndarray
    var: np.ndarray
    count: float

    def __setstate__(self, state: Any) -> None:
        if not isinstance(state, dict):
            raise UnsafePickleError(f"RunningMeanStd state must be a dict, got {type(state).__name__}")
        missing = {"mean", "var", "count"} - set(state)
        if missing:
            raise UnsafePickleError(f"RunningMeanStd state lacks {sorted(missing)}")
        self.mean = np.asarray(state["mean"], dtype=np.float64)
        self.var = np.asarray(state["var"], dtype=np.float64)
        self.count = float(state["count"])

    def __repr__(self) -> str:
        return f"RunningMeanStd(shape={self.mean.shape}, count={self.count})"


def _numpy_global(module_suffix: str, name: str) -> Any:
    return getattr(importlib.import_module(f"{_NUMPY_CORE}.{module_suffix}"), name)


#: Globals a pickle of numpy arrays, numpy scalars and builtin containers needs, as ``(module, name)``
#: after the ``numpy.core`` -> ``numpy._core`` mapping. Values are resolved lazily.
NUMPY_GLOBALS: dict[tuple[str, str], Any] = {
    ("numpy._core.multiarray", "_reconstruct"): lambda: _numpy_global("multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "scalar"): lambda: _numpy_global("multiarray", "scalar"),
    ("numpy._core.numeric", "_frombuffer"): lambda: _numpy_global("numeric", "_frombuffer"),
    ("numpy", "ndarray"): lambda: np.ndarray,
    ("numpy", "dtype"): lambda: np.dtype,
    # Protocol-2 pickles encode bytes as latin-1 text and decode them with _codecs.encode.
    ("_codecs", "encode"): lambda: importlib.import_module("_codecs").encode,
    ("builtins", "set"): lambda: set,
    ("builtins", "frozenset"): lambda: frozenset,
    ("builtins", "bytearray"): lambda: bytearray,
    ("builtins", "complex"): lambda: complex,
    ("collections", "OrderedDict"): lambda: importlib.import_module("collections").OrderedDict,
}

#: :data:`NUMPY_GLOBALS` plus the class of PGMORL's ``EP_env_params_{i}.pkl`` files, mapped to
#: :class:`RunningMeanStd`.
PGMORL_GLOBALS: dict[tuple[str, str], Any] = {
    **NUMPY_GLOBALS,
    ("baselines.common.running_mean_std", "RunningMeanStd"): lambda: RunningMeanStd,
}


class _RestrictedUnpickler(pickle.Unpickler):
    def __init__(self, file: io.BufferedIOBase, source: str, allowed: Mapping[tuple[str, str], Any]) -> None:
        super().__init__(file)
        self._source = source
        self._allowed = allowed

    def find_class(self, module: str, name: str) -> Any:
        canonical, canonical_name = module, name
        # Python 2 names (protocol 2 pickles write __builtin__.set), as the stock Unpickler maps them.
        if (module, name) in _compat_pickle.NAME_MAPPING:
            canonical, canonical_name = _compat_pickle.NAME_MAPPING[(module, name)]
        elif module in _compat_pickle.IMPORT_MAPPING:
            canonical = _compat_pickle.IMPORT_MAPPING[module]
        if canonical.startswith("numpy.core"):
            canonical = canonical.replace("numpy.core", "numpy._core", 1)
        factory = self._allowed.get((canonical, canonical_name))
        if factory is None:
            raise UnsafePickleError(
                f"{self._source}: refusing to load the global '{module}.{name}': it is not on the allow-list "
                f"(numpy arrays and builtin containers); nothing was run"
            )
        return factory()

    def persistent_load(self, pid: Any) -> Any:
        raise UnsafePickleError(f"{self._source}: refusing a persistent id {pid!r} (not allowed)")


def loads_pickle(data: bytes, source: str = "<bytes>", allowed: Mapping[tuple[str, str], Any] = NUMPY_GLOBALS) -> Any:
    """
    Unpickle bytes, resolving only the allowed globals.

    :param data: the pickle
    :param source: a name for error messages
    :param allowed: ``(module, name) -> zero-argument factory`` of the object to return for that global
    :raises UnsafePickleError: naming the source and the refused global
    """
    try:
        return _RestrictedUnpickler(io.BytesIO(data), source, allowed).load()
    except UnsafePickleError:
        raise
    except Exception as error:  # a truncated or corrupt file surfaces as many error types
        raise pickle.UnpicklingError(f"{source}: not a readable pickle ({type(error).__name__}: {error})") from error


def load_pickle(path: str | os.PathLike[str], allowed: Mapping[tuple[str, str], Any] = NUMPY_GLOBALS) -> Any:
    """
    Unpickle a file, resolving only the allowed globals (by default: numpy arrays and builtin containers).

    :param path: the file
    :param allowed: the allow-list; :data:`PGMORL_GLOBALS` for PGMORL's ``EP_env_params_{i}.pkl``
    :raises UnsafePickleError: naming the file and the refused global
    """
    with open(path, "rb") as file:
        data = file.read()
    return loads_pickle(data, source=os.fspath(path), allowed=allowed)
