"""Files that a user may be handed: payloads that run a command when unpickled, and edited or damaged copies."""

from __future__ import annotations

import base64
import json
import os
import pickle
import shutil
import struct
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from sb3_prmorl.cli import main


class RunsCommand:
    """Unpickling this object runs ``touch marker`` (``os.system``): the marker file shows whether code ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self) -> tuple[Any, ...]:
        return (os.system, (f"touch {self.marker}",))


def serialized(value: Any) -> dict[str, str]:
    """``value`` the way SB3 writes a pickled attribute into a model's ``data`` JSON."""
    return {":type:": "<class 'object'>", ":serialized:": base64.b64encode(pickle.dumps(value)).decode()}


def rewrite_zip_entry(path: Path, entry: str, transform: Callable[[bytes], bytes], output: Path) -> Path:
    """A copy of the zip ``path`` at ``output`` with ``entry`` replaced by ``transform(old content)``."""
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
