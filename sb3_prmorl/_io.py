"""Atomic file writes: write to a temporary file beside the target, then rename (or hard-link) it into place."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], exclusive: bool = False) -> Iterator[Path]:
    """
    Yield a temporary path in the target's folder; on success it replaces ``path`` in one ``os.replace``.

    A reader never sees a half-written file, and a failed write leaves the old file (if any) untouched.

    :param path: the final file path; its folder is created if missing
    :param exclusive: never replace an existing ``path``: the file is hard-linked into place, which fails with
        :class:`FileExistsError` (leaving ``path`` as it was) where ``path`` exists, even when another process
        created it a moment before
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    # Keep the suffix so writers that pick a format from the extension (savefig) still do.
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=f".tmp{target.suffix}", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp makes the file private (0600); give it the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        if exclusive:
            os.link(tmp, target)
        else:
            os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """
    Write ``text`` (UTF-8) to ``path`` atomically.

    :param path: the file path
    :param text: the content
    """
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_text_exclusive(path: str | os.PathLike[str], text: str) -> bool:
    """
    Write ``text`` (UTF-8) to ``path`` atomically unless ``path`` exists; of several concurrent writers one wins.

    :param path: the file path
    :param text: the content
    :return: whether this call wrote the file (``False``: it existed and was left as it was)
    """
    try:
        with atomic_path(path, exclusive=True) as tmp:
            tmp.write_text(text, encoding="utf-8")
    except FileExistsError:
        return False
    return True


def load_versioned_state(path: str | os.PathLike[str], what: str, version: int) -> dict[str, Any]:
    """
    Read a ``torch.save`` dict of one of our file kinds with torch's restricted unpickler (``weights_only``: no
    code from the file runs) and check its ``"format"`` entry.

    :param path: the file
    :param what: the kind of file, for the errors (``"SAC run state"``)
    :param version: the format version this code reads
    :raises ValueError: for a file torch cannot read as tensors and plain values, or one of another version
    """
    import torch

    try:
        state = torch.load(path, weights_only=True)
    except Exception as error:
        raise ValueError(f"{path}: not a {what} ({type(error).__name__}: {error})") from error
    if not isinstance(state, dict) or state.get("format") != version:
        found = state.get("format") if isinstance(state, dict) else type(state).__name__
        raise ValueError(f"{path}: {what} format {found!r}, this version reads {version}")
    return state
