"""A restricted unpickler for files from outside (D4MORL datasets, PGMORL environment parameters, saved models).

``pickle.load`` runs whatever a file names, so a pickle from the internet can execute code. The unpickler
here resolves only an allow-list of globals (what numpy needs to rebuild arrays, scalars and dtypes, and a
few builtin containers) and refuses any other global *before* importing or calling it, with an error that
names the file and the global. Containers that pickle encodes as opcodes (dict, list, tuple, str, bytes,
numbers, booleans, None) need no global and always load.

Saved models (:func:`model_global`) also name classes: gymnasium spaces, torch optimisers, SB3's schedules and
this package's own classes. A class may be instantiated while unpickling; no function is called but the
handful of constructors named in :func:`model_global`.
"""

from __future__ import annotations

import _compat_pickle
import importlib
import io
import os
import pickle
import types
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

__all__ = [
    "NUMPY_GLOBALS",
    "PGMORL_GLOBALS",
    "RunningMeanStd",
    "UnsafePickleError",
    "load_pickle",
    "loads_pickle",
    "load_policy",
    "load_torch",
    "model_global",
]

# numpy 2 moved numpy.core to numpy._core; pickles written by numpy 1 name the old module.
_NUMPY_CORE = "numpy._core" if int(np.__version__.split(".")[0]) >= 2 else "numpy.core"


class UnsafePickleError(pickle.UnpicklingError, ValueError):
    """A pickle that names a global outside the allow-list (nothing of it was run); a ``ValueError`` too."""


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


#: The globals a pickle may name: ``(module, name) -> zero-argument factory of the object``, or a function
#: ``(module, name) -> the object, or None to refuse`` (an allow-list written as rules).
AllowList = Mapping[tuple[str, str], Any] | Callable[[str, str], Any]

# Constructors that a seeded numpy Generator (a space's RNG) and SB3's schedules pickle to.
_MODEL_CALLABLES = {
    ("numpy.random._pickle", "__generator_ctor"),
    ("numpy.random._pickle", "__bit_generator_ctor"),
    ("numpy.random._pickle", "__randomstate_ctor"),
    ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
    ("numpy.random.bit_generator", "SeedSequence"),
    ("numpy.random._generator", "Generator"),
    ("numpy.random._pcg64", "PCG64"),
    ("numpy.random._pcg64", "PCG64DXSM"),
    ("numpy.random._mt19937", "MT19937"),
    ("numpy.random._philox", "Philox"),
    ("numpy.random._sfc64", "SFC64"),
    ("numpy.random.mtrand", "RandomState"),
    ("collections", "deque"),
    ("stable_baselines3.common.utils", "ConstantSchedule"),
    ("stable_baselines3.common.utils", "FloatSchedule"),
    ("stable_baselines3.common.utils", "LinearSchedule"),
    # torch.save's tensors (torch.load resolves their storages itself).
    ("torch._utils", "_rebuild_tensor_v2"),
    ("torch._utils", "_rebuild_parameter"),
    # The learning-rate placeholder that PRMORL policies save for their constructor.
    ("sb3_prmorl.policies", "_placeholder_schedule"),
}


def model_global(module: str, name: str) -> Any:
    """
    Resolve a global that a file saved by this project may name (a model's ``:serialized:`` attributes, a policy
    file), or refuse it (``None``): numpy arrays, scalars and random generators, builtin containers,
    ``collections.deque``, gymnasium space classes, torch optimiser and activation classes, torch tensors,
    SB3's schedule classes, and the classes of this package. Other functions and classes are refused, and no
    module outside these is imported.

    :param module: the module the pickle names (already mapped from Python 2 / numpy 1 names)
    :param name: the name in that module
    :return: the object, or ``None``
    """
    factory = NUMPY_GLOBALS.get((module, name))
    if factory is not None:
        return factory()
    if "." in name:
        return None  # a nested name (Outer.inner): nothing saved here needs one
    if (module, name) in _MODEL_CALLABLES:
        return _import_global(module, name)
    own = module == "sb3_prmorl" or (module.startswith("sb3_prmorl.") and module != "sb3_prmorl.__main__")
    library = module.startswith(("gymnasium.spaces", "torch.optim")) or module == "torch.nn.modules.activation"
    if not (own or library):
        return None
    value = _import_global(module, name)
    if not isinstance(value, type):
        return None  # a function: never called from a file
    if own:
        # Only a class defined there, as pickle names it: a package module's namespace also holds the classes it
        # imports (`from subprocess import Popen` would make sb3_prmorl.<module>.Popen resolve).
        return value if value.__module__ == module else None
    import torch as th
    from gymnasium import spaces

    return value if issubclass(value, (spaces.Space, th.optim.Optimizer, th.nn.Module)) else None


def _import_global(module: str, name: str) -> Any:
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        return None


class _AllowListUnpickler(pickle.Unpickler):
    """An unpickler that resolves only the globals of an allow-list."""

    def __init__(self, file: io.BufferedIOBase, source: str, allowed: AllowList, **kwargs: Any) -> None:
        super().__init__(file, **kwargs)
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
        if callable(self._allowed):
            value = self._allowed(canonical, canonical_name)
        else:
            factory = self._allowed.get((canonical, canonical_name))
            value = None if factory is None else factory()
        if value is None:
            raise UnsafePickleError(
                f"{self._source}: refusing to load the global '{module}.{name}': it is not on the allow-list; "
                f"nothing was run"
            )
        return value


class _RestrictedUnpickler(_AllowListUnpickler):
    """:class:`_AllowListUnpickler` for plain pickles, which have no persistent ids."""

    def persistent_load(self, pid: Any) -> Any:
        raise UnsafePickleError(f"{self._source}: refusing a persistent id {pid!r} (not allowed)")


def loads_pickle(data: bytes, source: str = "<bytes>", allowed: AllowList = NUMPY_GLOBALS) -> Any:
    """
    Unpickle bytes, resolving only the allowed globals.

    :param data: the pickle
    :param source: a name for error messages
    :param allowed: ``(module, name) -> zero-argument factory`` of the object to return for that global, or a
        function ``(module, name) -> object or None`` such as :func:`model_global`
    :raises UnsafePickleError: naming the source and the refused global
    """
    try:
        return _RestrictedUnpickler(io.BytesIO(data), source, allowed).load()
    except UnsafePickleError:
        raise
    except Exception as error:  # a truncated or corrupt file surfaces as many error types
        raise pickle.UnpicklingError(f"{source}: not a readable pickle ({type(error).__name__}: {error})") from error


def load_pickle(path: str | os.PathLike[str], allowed: AllowList = NUMPY_GLOBALS) -> Any:
    """
    Unpickle a file, resolving only the allowed globals (by default: numpy arrays and builtin containers).

    :param path: the file
    :param allowed: the allow-list; :data:`PGMORL_GLOBALS` for PGMORL's ``EP_env_params_{i}.pkl``
    :raises UnsafePickleError: naming the file and the refused global
    """
    with open(path, "rb") as file:
        data = file.read()
    return loads_pickle(data, source=os.fspath(path), allowed=allowed)


def load_torch(path: str | os.PathLike[str], map_location: Any = None, allowed: AllowList = model_global) -> Any:
    """
    ``torch.load`` of a file that holds more than tensors (an SB3 policy file: its constructor arguments beside
    the weights), resolving only the allowed globals, so that nothing in the file is run.

    :param path: the file written by ``torch.save``
    :param map_location: ``torch.load``'s
    :param allowed: the allow-list (default :func:`model_global`)
    :raises UnsafePickleError: naming the file and a refused global (a ``ValueError`` too)
    :raises ValueError: naming the file when it is not a readable torch file
    """
    import torch as th

    source = os.fspath(path)
    module = _torch_pickle_module(source, allowed)
    try:
        return th.load(path, map_location=map_location, weights_only=False, pickle_module=module)
    except UnsafePickleError:
        raise
    except (pickle.UnpicklingError, RuntimeError, EOFError) as error:
        raise ValueError(f"{source}: not a readable torch file ({error})") from error


def load_policy(
    policy_class: type, path: str | os.PathLike[str], device: Any = "auto", allow_pickle: bool = False
) -> Any:
    """
    SB3's ``BasePolicy.load`` (a file of ``policy.save``) without running code from the file: the constructor
    arguments are read through :func:`load_torch` instead of ``torch.load(weights_only=False)``.

    :param policy_class: the policy class to build
    :param path: the file
    :param device: where to put the policy
    :param allow_pickle: read the file with plain ``torch.load(weights_only=False)``, which runs whatever the file
        names: **unsafe for files you do not trust**
    :raises ValueError: naming the file and the refused global, or the problem
    """
    import torch as th
    from stable_baselines3.common.utils import get_device

    device = get_device(device)
    if allow_pickle:
        saved = th.load(path, map_location=device, weights_only=False)
    else:
        saved = load_torch(path, map_location=device)
    if not isinstance(saved, dict) or not {"data", "state_dict"} <= saved.keys():
        raise ValueError(f"{os.fspath(path)}: not a policy file (expected the keys 'data' and 'state_dict')")
    policy = policy_class(**saved["data"])
    policy.load_state_dict(saved["state_dict"])
    return policy.to(device)


def _torch_pickle_module(source: str, allowed: AllowList) -> types.ModuleType:
    """A stand-in for the ``pickle`` module whose ``Unpickler`` resolves only the allowed globals."""

    class Unpickler(_AllowListUnpickler):
        # torch sets persistent_load (its storages) on the instance, so this class must not define it.
        def __init__(self, file: io.BufferedIOBase, **kwargs: Any) -> None:
            super().__init__(file, source, allowed, **kwargs)

    def load(file: io.BufferedIOBase, **kwargs: Any) -> Any:
        # torch's files before 1.6 were plain pickles
        return Unpickler(file, **kwargs).load()

    module = types.ModuleType("sb3_prmorl_restricted_pickle")
    module.Unpickler = Unpickler  # type: ignore[attr-defined]
    module.load = load  # type: ignore[attr-defined]
    module.UnpicklingError = pickle.UnpicklingError  # type: ignore[attr-defined]
    return module
