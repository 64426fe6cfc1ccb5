"""Files that a user may be handed: payloads that run a command when unpickled, and edited or damaged copies."""

from __future__ import annotations

import base64
import io
import json
import os
import pickle
import shutil
import struct
import sys
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import pytest
import torch as th

from sb3_prmorl.cli import main

#: Where a rewritten zip goes: a path or an in-memory file.
OutputT = TypeVar("OutputT", Path, io.BytesIO)


class RunsCommand:
    """Unpickling this object runs ``touch marker`` (``os.system``): the marker file shows whether code ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self) -> tuple[Any, ...]:
        return (os.system, (f"touch {self.marker}",))


@dataclass(frozen=True)
class Global:
    """A global named exactly as written (``"posix.system"``), whatever the running Python would call it."""

    name: str


@dataclass(frozen=True)
class Call:
    """``function(*args)`` in a pickle: the function (a dotted name, or another call's result), its args, REDUCE."""

    function: str | Call
    args: tuple[Any, ...] = ()


@dataclass(frozen=True)
class New:
    """``cls.__new__(cls, *args)`` in a pickle (NEWOBJ): how protocol 2 rebuilds an object without calling it."""

    cls: str
    args: tuple[Any, ...] = ()


@dataclass(frozen=True)
class Build:
    """``target`` given ``state`` in a pickle (BUILD): its ``__setstate__``, else an update of its attributes."""

    target: Any
    state: Any


def crafted_pickle(value: Any) -> bytes:
    """
    A pickle of a tree of :class:`Call`, :class:`New`, :class:`Build`, :class:`Global`, ``str``, ``bytes``,
    ``int``, ``None``, ``tuple`` and ``dict``, written opcode by opcode, so that a file names the globals an attacker
    chooses, in the order they appear in ``value`` (a call's function before its arguments). Its header says
    protocol 2, under which ``pickle`` maps Python 2 names.
    """
    out = bytearray(b"\x80\x02")

    def write(item: Any) -> None:
        if isinstance(item, Global):
            module, name = item.name.rsplit(".", 1)
            out.extend(b"c%s\n%s\n" % (module.encode(), name.encode()))
        elif isinstance(item, Call):
            write(Global(item.function) if isinstance(item.function, str) else item.function)
            write(item.args)
            out.extend(pickle.REDUCE)
        elif isinstance(item, New):
            write(Global(item.cls))
            write(item.args)
            out.extend(pickle.NEWOBJ)
        elif isinstance(item, Build):
            write(item.target)
            write(item.state)
            out.extend(pickle.BUILD)
        elif isinstance(item, tuple):
            out.extend(pickle.MARK)
            for element in item:
                write(element)
            out.extend(pickle.TUPLE)
        elif isinstance(item, dict):
            out.extend(pickle.EMPTY_DICT + pickle.MARK)
            for key, element in item.items():
                write(key)
                write(element)
            out.extend(pickle.SETITEMS)
        elif isinstance(item, (str, bytes)):
            content, opcode = (item.encode(), pickle.BINUNICODE) if isinstance(item, str) else (item, pickle.BINBYTES)
            out.extend(opcode + struct.pack("<I", len(content)) + content)
        elif isinstance(item, int):
            out.extend(pickle.BININT + struct.pack("<i", item))
        elif item is None:
            out.extend(pickle.NONE)
        else:
            raise TypeError(f"cannot write a {type(item).__name__}")

    write(value)
    return bytes(out + pickle.STOP)


def marker_payloads(marker: Path) -> dict[str, Any]:
    """
    Call trees that create ``marker`` when unpickled, by the global each one names first: the builtins that
    evaluate, import or open, and the library functions and classes that run a command or another pickle.
    """
    touch = f"touch {marker}"
    create = f"open({str(marker)!r}, 'w').close()"
    os_module = Call("builtins.__import__", ("os",))
    system = Call("builtins.getattr", (os_module, "system"))
    return {
        "builtins.eval": Call("builtins.eval", (create,)),
        "builtins.exec": Call("builtins.exec", (create,)),
        "builtins.getattr": Call(system, (touch,)),
        "builtins.__import__": (os_module, Call(system, (touch,))),
        "builtins.open": Call("builtins.open", (str(marker), "w")),
        "__builtin__.eval": Call("__builtin__.eval", (create,)),  # a Python 2 name, mapped to builtins
        "operator.attrgetter": Call(Call(Call("operator.attrgetter", ("system",)), (os_module,)), (touch,)),
        "functools.partial": Call(Call("functools.partial", (Global("os.system"), touch))),
        "subprocess.check_call": Call("subprocess.check_call", (("touch", str(marker)),)),
        "subprocess.Popen": Call("subprocess.Popen", (("touch", str(marker)),)),
        "posix.system": Call("posix.system", (touch,)),
        "os.system": Call("os.system", (touch,)),
        "pickle.loads": Call("pickle.loads", (crafted_pickle(Call("os.system", (touch,))),)),
    }


#: The module that the ``planted_module`` fixture plants, and an env id that makes gymnasium import it: a loader that
#: makes an env of an id from a file imports any module on the path.
PLANTED_MODULE = "planted_mod"
PLANTED_ENV_ID = f"{PLANTED_MODULE}:X-v0"


@pytest.fixture(name="planted_module")
def planted_module_fixture(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """
    The fixture ``planted_module`` (import this function to use it): the module :data:`PLANTED_MODULE` first on
    ``sys.path``, which creates a marker file when it is imported, as an attacker's module anywhere on the path would
    run; yields the marker, which must not exist after a load.
    """
    marker = tmp_path / "planted_module_imported"
    (tmp_path / f"{PLANTED_MODULE}.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield marker
    sys.modules.pop(PLANTED_MODULE, None)  # so that the next test's import runs the module again


def serialized_pickle(blob: bytes) -> dict[str, str]:
    """The pickle ``blob`` the way SB3 writes a pickled attribute into a model's ``data`` JSON."""
    return {":type:": "<class 'object'>", ":serialized:": base64.b64encode(blob).decode()}


def serialized(value: Any) -> dict[str, str]:
    """``value`` the way SB3 writes a pickled attribute into a model's ``data`` JSON."""
    return serialized_pickle(pickle.dumps(value))


def torch_file_bytes(blob: bytes) -> bytes:
    """A ``torch.save`` file (a zip) whose object pickle, ``data.pkl``, is ``blob``."""
    saved, output = io.BytesIO(), io.BytesIO()
    th.save({}, saved)
    return rewrite_zip_entry(saved, "archive/data.pkl", lambda _: blob, output).getvalue()


def rewrite_zip_entry(
    path: Path | io.BytesIO, entry: str, transform: Callable[[bytes], bytes], output: OutputT
) -> OutputT:
    """A copy of the zip ``path`` (a file, or one in memory) at ``output`` with ``entry`` replaced by ``transform``."""
    with zipfile.ZipFile(path) as source, zipfile.ZipFile(output, "w") as target:
        for info in source.infolist():
            content = source.read(info.filename)
            target.writestr(info, transform(content) if info.filename == entry else content)
    return output


def flip_bytes_in_zip_entry(path: Path, entry: str, output: Path, n_bytes: int = 64) -> Path:
    """A copy of the zip ``path`` whose bytes in the middle of ``entry``'s data are inverted (its CRC kept)."""
    shutil.copy(path, output)
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo(entry)
    content = bytearray(output.read_bytes())
    # The entry's data follow its 30-byte local header, its name and its extra field.
    name_length, extra_length = struct.unpack("<HH", content[info.header_offset + 26 : info.header_offset + 30])
    start = info.header_offset + 30 + name_length + extra_length + info.compress_size // 2
    content[start : start + n_bytes] = bytes(b ^ 0xFF for b in content[start : start + n_bytes])
    output.write_bytes(bytes(content))
    return output


def edit_model_data(path: Path, edit: Callable[[dict[str, Any]], None], output: Path) -> Path:
    """A copy of a model file whose ``data`` JSON went through ``edit`` (in place)."""

    def transform(content: bytes) -> bytes:
        data = json.loads(content)
        edit(data)
        return json.dumps(data).encode()

    return rewrite_zip_entry(path, "data", transform, output)


def truncated_copy(path: Path, output: Path, fraction: float = 0.5) -> Path:
    """The first ``fraction`` of a file's bytes."""
    content = path.read_bytes()
    output.write_bytes(content[: int(len(content) * fraction)])
    return output


def assert_api_error(load: Callable[[Any], Any], path: Any, error_type: type[Exception], expected: str) -> None:
    """``load(path)`` raises ``error_type`` with a one-line message that holds ``expected``."""
    with pytest.raises(error_type) as error:
        load(path)
    message = str(error.value)
    assert expected in message and "\n" not in message, message


def assert_cli_error(capsys: pytest.CaptureFixture[str], argv: list[str], *expected: str) -> str:
    """``sb3-prmorl argv`` exits with code 2 and one line on stderr that holds every ``expected`` text."""
    assert main(argv) == 2
    error = capsys.readouterr().err
    lines = error.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in error, error
    for text in expected:
        assert text in lines[0], (text, lines[0])
    return lines[0]
