"""A restricted unpickler for files from outside (D4MORL datasets, PGMORL environment parameters, saved models).

``pickle.load`` runs whatever a file names, so a pickle from the internet can execute code. The unpickler
here resolves only an allow-list of globals (what numpy needs to rebuild arrays, scalars and dtypes, and a
few builtin containers) and refuses any other global *before* importing or calling it, with an error that
names the file and the global. Containers that pickle encodes as opcodes (dict, list, tuple, str, bytes,
numbers, booleans, None) need no global and always load.

Saved models (:func:`model_global`) also name classes: gymnasium spaces, torch optimisers, SB3's schedules and
this package's own classes, admitted by rule. Pickle's REDUCE opcode calls the global before it with arguments of
the file's choosing, and the C unpickler cannot tell a class stored as a value (a model's policy class) from a class
called (``PRMORL("MSEPolicy", "module:Env-v0")`` imports ``module``). Pickles read with such an allow-list therefore
go through a pure-Python unpickler that calls only the constructors that saved models and policies use
(:data:`MODEL_CALLS`), rebuilds other objects as protocol 2 does (``cls.__new__``, then their attributes) and refuses
the other ways a file could make a class's code run. An allow-list written out one global at a time (the dataset
ones) names only constructors that are safe to call, so it keeps the C unpickler, several times faster on datasets.
"""

from __future__ import annotations

import _compat_pickle
import collections
import functools
import importlib
import io
import os
import pickle
import types
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

__all__ = [
    "MODEL_CALLS",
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


#: The globals a pickle may name: ``(module, name) -> zero-argument factory of the object`` (a file may also call
#: each of them, so name only constructors that are safe to call with any arguments), or a function
#: ``(module, name) -> the object, or None to refuse`` (an allow-list written as rules; a file may call only
#: :data:`MODEL_CALLS` of what it admits).
AllowList = Mapping[tuple[str, str], Any] | Callable[[str, str], Any]

#: What a pickle read with an allow-list of rules (:func:`model_global`) may call, as ``(module, name)``: the
#: constructors that saved models and policy files call (numpy arrays, scalars and dtypes; bytes and builtin
#: containers; a space's seeded numpy Generator; torch tensors). Each builds a value from data and calls nothing
#: of its arguments, which may not hold other globals or objects rebuilt from a class.
MODEL_CALLS: frozenset[tuple[str, str]] = frozenset(
    {
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "scalar"),
        ("numpy._core.numeric", "_frombuffer"),
        ("numpy", "dtype"),
        ("_codecs", "encode"),
        ("builtins", "set"),
        ("builtins", "frozenset"),
        ("builtins", "bytearray"),
        ("builtins", "complex"),
        ("collections", "OrderedDict"),
        ("collections", "deque"),
        ("numpy.random._pickle", "__generator_ctor"),
        ("numpy.random._pickle", "__bit_generator_ctor"),
        ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
        # torch.save's tensors (torch.load resolves their storages itself).
        ("torch._utils", "_rebuild_tensor_v2"),
    }
)

# Globals outside the rules of model_global that saved models name: the constructors above, the classes that numpy's
# generator constructors take, SB3's schedules, and the learning-rate placeholder that PRMORL policies save.
_MODEL_GLOBALS = MODEL_CALLS | {
    ("numpy.random.bit_generator", "SeedSequence"),
    ("numpy.random._pcg64", "PCG64"),
    ("numpy.random._pcg64", "PCG64DXSM"),
    ("numpy.random._mt19937", "MT19937"),
    ("numpy.random._philox", "Philox"),
    ("numpy.random._sfc64", "SFC64"),
    ("stable_baselines3.common.utils", "ConstantSchedule"),
    ("stable_baselines3.common.utils", "FloatSchedule"),
    ("stable_baselines3.common.utils", "LinearSchedule"),
    ("sb3_prmorl.policies", "_placeholder_schedule"),
}

# Classes that a call may take as an argument: numpy's _reconstruct builds an ndarray, __bit_generator_ctor
# instantiates the bit generator it is given, __pyx_unpickle_SeedSequence allocates a SeedSequence.
_ARGUMENT_CLASSES = (np.ndarray, np.random.BitGenerator, np.random.SeedSequence)

# Where the __setstate__ methods that BUILD may call are defined: numpy's and gymnasium spaces' only store the state
# (the spaces' fill in defaults of older versions). Others may run anything (gymnasium's EzPickle calls the class).
_SETSTATE_MODULES = ("numpy", "gymnasium.spaces")


def model_global(module: str, name: str) -> Any:
    """
    Resolve a global that a file saved by this project may name (a model's ``:serialized:`` attributes, a policy
    file), or refuse it (``None``): numpy arrays, scalars and random generators, builtin containers,
    ``collections.deque``, gymnasium space classes, torch optimiser and activation classes, torch tensors,
    SB3's schedule classes, and the classes of this package. Other functions and classes are refused, and no
    module outside these is imported. Of these, a file may call only :data:`MODEL_CALLS`.

    :param module: the module the pickle names (already mapped from Python 2 / numpy 1 names)
    :param name: the name in that module
    :return: the object, or ``None``
    """
    factory = NUMPY_GLOBALS.get((module, name))
    if factory is not None:
        return factory()
    if "." in name:
        return None  # a nested name (Outer.inner): nothing saved here needs one
    if (module, name) in _MODEL_GLOBALS:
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


#: Classes of this package that moved to another module, as older model files name them: ``old -> new``.
MOVED_CLASSES: dict[tuple[str, str], tuple[str, str]] = {
    ("sb3_prmorl.adaptation", "BCWeightTable"): ("sb3_prmorl.bc_weights", "BCWeightTable"),
}


def _canonical(module: str, name: str) -> tuple[str, str]:
    """
    A global as this Python, numpy and package name it: Python 2 names (protocol 2 pickles write ``__builtin__.set``)
    mapped as the stock unpickler maps them, numpy 1's ``numpy.core`` as ``numpy._core``, and the
    :data:`MOVED_CLASSES` of this package at their new place.

    :param module: the module the pickle names
    :param name: the name in that module
    :return: ``(module, name)``
    """
    if (module, name) in _compat_pickle.NAME_MAPPING:
        module, name = _compat_pickle.NAME_MAPPING[(module, name)]
    elif module in _compat_pickle.IMPORT_MAPPING:
        module = _compat_pickle.IMPORT_MAPPING[module]
    if module.startswith("numpy.core"):
        module = module.replace("numpy.core", "numpy._core", 1)
    return MOVED_CLASSES.get((module, name), (module, name))


class _AllowListResolver:
    """The part of an unpickler that resolves only the globals of an allow-list (a mixin of the two below)."""

    def __init__(self, file: io.BufferedIOBase, source: str, allowed: AllowList, **kwargs: Any) -> None:
        super().__init__(file, **kwargs)
        self._source = source
        self._allowed = allowed

    def find_class(self, module: str, name: str) -> Any:
        canonical, canonical_name = _canonical(module, name)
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


class _FastUnpickler(_AllowListResolver, pickle.Unpickler):
    """The C unpickler over an allow-list whose every global may be called (a mapping)."""


class _StrictUnpickler(_AllowListResolver, pickle._Unpickler):
    """
    The pure-Python unpickler over an allow-list of rules, which admits classes that must not be called: a file may
    call only :data:`MODEL_CALLS`, with arguments that hold neither other globals nor objects rebuilt from a class;
    NEWOBJ rebuilds objects of the allowed classes with ``cls.__new__``; BUILD sets their attributes, or calls a
    ``__setstate__`` of numpy or of a gymnasium space, and never changes a global.
    """

    dispatch = dict(pickle._Unpickler.dispatch)

    def __init__(self, file: io.BufferedIOBase, source: str, allowed: AllowList, **kwargs: Any) -> None:
        super().__init__(file, source, allowed, **kwargs)
        # By id: each global resolved, by the name the file wrote; the callable ones; each rebuilt object, by the
        # name of its class. The objects are kept, so that no id is reused while the file loads.
        self._globals: dict[int, tuple[str, Any]] = {}
        self._callable: set[int] = set()
        self._rebuilt: dict[int, tuple[str, Any]] = {}

    def find_class(self, module: str, name: str) -> Any:
        value = super().find_class(module, name)
        self._globals[id(value)] = (f"{module}.{name}", value)
        if _canonical(module, name) in MODEL_CALLS:
            self._callable.add(id(value))
        return value

    def _refusal(self, what: str) -> UnsafePickleError:
        return UnsafePickleError(f"{self._source}: refusing {what}; nothing was run")

    def _name(self, value: Any) -> str:
        """How an error names an object: the global it was loaded as, the global of its class, or its type."""
        if id(value) in self._globals:
            return f"the global '{self._globals[id(value)][0]}'"
        if id(value) in self._rebuilt:
            return f"an object of the global '{self._rebuilt[id(value)][0]}'"
        return f"a {type(value).__qualname__} object"

    def _check_data(self, value: Any, receiver: str) -> None:
        """
        Refuse a value handed to ``receiver`` (the arguments of a call) that holds a global other than the callable
        ones and :data:`_ARGUMENT_CLASSES`, or an object rebuilt from a class, whose methods the receiver could run.

        :param value: the value, searched through containers and object arrays
        :param receiver: what gets it, for the error
        """
        pending, seen = [value], set()
        while pending:
            item = pending.pop()
            if id(item) in seen:
                continue
            seen.add(id(item))
            argument_class = isinstance(item, type) and issubclass(item, _ARGUMENT_CLASSES)
            if id(item) in self._rebuilt or (
                id(item) in self._globals and id(item) not in self._callable and not argument_class
            ):
                raise self._refusal(f"to pass {self._name(item)} to {receiver}")
            if isinstance(item, dict):
                pending.extend(item.keys())
                pending.extend(item.values())
            elif isinstance(item, (tuple, list, set, frozenset, collections.deque)):
                pending.extend(item)
            elif isinstance(item, np.ndarray) and item.dtype.hasobject:
                pending.extend(item.flat)

    def _check_call(self, function: Any, args: Any) -> None:
        if id(function) not in self._callable:
            raise self._refusal(
                f"to call {self._name(function)}: a file may name the classes of this allow-list but call only the "
                f"constructors of numpy values, containers, random generators and tensors"
            )
        self._check_data(args, f"a call of {self._name(function)}")

    def _load_reduce(self) -> None:
        self._check_call(self.stack[-2], self.stack[-1])
        pickle._Unpickler.load_reduce(self)

    def _instantiate(self, klass: Any, args: tuple[Any, ...]) -> None:
        # INST and OBJ (Python 2's old-style instances) call the class.
        self._check_call(klass, args)
        super()._instantiate(klass, args)

    def _rebuild(self, load: Callable[[Any], None], cls: Any, *arguments: Any) -> None:
        """
        NEWOBJ or NEWOBJ_EX (``cls.__new__(cls, ...)``) of a class the file names; remember the object.

        :param load: the stock unpickler's handler of the opcode
        :param cls: the class
        :param arguments: the arguments of ``__new__`` (and the keyword arguments of NEWOBJ_EX)
        """
        if id(cls) not in self._globals or not isinstance(cls, type):
            raise self._refusal(f"to rebuild an object with {self._name(cls)}: not a class that the file names")
        self._check_data(arguments, f"{self._name(cls)}.__new__")
        load(self)
        if id(cls) not in self._callable:
            self._rebuilt[id(self.stack[-1])] = (self._globals[id(cls)][0], self.stack[-1])

    def _load_newobj(self) -> None:
        self._rebuild(pickle._Unpickler.load_newobj, *self.stack[-2:])

    def _load_newobj_ex(self) -> None:
        self._rebuild(pickle._Unpickler.load_newobj_ex, *self.stack[-3:])

    def _load_build(self) -> None:
        target, state = self.stack[-2], self.stack[-1]
        if id(target) in self._globals:
            # Setting attributes of a class or function changes it for the whole process (a function's defaults).
            raise self._refusal(f"to set the state of {self._name(target)}")
        module = _setstate_module(target)
        if module is None:
            if type(state) is not dict:
                raise self._refusal(f"a state of {self._name(target)} that is not a dict of its attributes")
        elif not any(module == allowed or module.startswith(f"{allowed}.") for allowed in _SETSTATE_MODULES):
            what = "its own" if not module else f"defined in {module}"
            raise self._refusal(f"to call the __setstate__ ({what}) of {self._name(target)}")
        elif type(state) not in (dict, tuple):
            raise self._refusal(f"a state of {self._name(target)} that is a {type(state).__qualname__}")
        pickle._Unpickler.load_build(self)

    dispatch[pickle.REDUCE[0]] = _load_reduce
    dispatch[pickle.NEWOBJ[0]] = _load_newobj
    dispatch[pickle.NEWOBJ_EX[0]] = _load_newobj_ex
    dispatch[pickle.BUILD[0]] = _load_build


def _setstate_module(target: Any) -> str | None:
    """
    The module of the ``__setstate__`` that BUILD calls on ``target``: ``None`` where it sets the attributes instead,
    ``""`` where the method is not its class's (an attribute of the object itself, set by an earlier BUILD).

    :param target: the object BUILD gives a state
    """
    owner = next((cls for cls in type(target).__mro__ if "__setstate__" in vars(cls)), None)
    if "__setstate__" in getattr(target, "__dict__", {}) or (
        owner is None and getattr(target, "__setstate__", None) is not None
    ):
        return ""
    return None if owner is None else owner.__module__


def _unpickler_class(allowed: AllowList) -> type[_FastUnpickler] | type[_StrictUnpickler]:
    """
    The strict unpickler for an allow-list of rules (classes it admits must not be called), else the C one.

    :param allowed: the allow-list
    """
    return _StrictUnpickler if callable(allowed) else _FastUnpickler


def _refuse_persistent_id(source: str, pid: Any) -> Any:
    raise UnsafePickleError(f"{source}: refusing a persistent id {pid!r} (not allowed)")


def loads_pickle(data: bytes, source: str = "<bytes>", allowed: AllowList = NUMPY_GLOBALS) -> Any:
    """
    Unpickle bytes, resolving only the allowed globals.

    :param data: the pickle
    :param source: a name for error messages
    :param allowed: ``(module, name) -> zero-argument factory`` of the object to return for that global (each of
        which the file may call), or a function ``(module, name) -> object or None`` such as :func:`model_global`
        (of what it admits, the file may call only :data:`MODEL_CALLS`)
    :raises UnsafePickleError: naming the source and the refused global
    """
    unpickler = _unpickler_class(allowed)(io.BytesIO(data), source, allowed)
    # A plain pickle has no persistent ids (torch's files set their own function the same way).
    unpickler.persistent_load = functools.partial(_refuse_persistent_id, source)
    try:
        return unpickler.load()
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

    class Unpickler(_unpickler_class(allowed)):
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
