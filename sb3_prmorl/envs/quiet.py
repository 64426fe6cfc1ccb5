"""Keep MuJoCo's model-compiler deprecation notice out of the terminal and out of MUJOCO_LOG.TXT."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import threading
import warnings
from collections.abc import Iterator

import mujoco

#: Substring of the notice MuJoCo 4 prints for every ``half_cheetah.xml`` it compiles.
SETTOTALMASS_NOTICE = "'settotalmass' is deprecated"

_lock = threading.RLock()
_depth = 0


@contextlib.contextmanager
def quiet_mujoco_compiler(notice: str = SETTOTALMASS_NOTICE) -> Iterator[None]:
    """
    Silence one MuJoCo compiler notice, and nothing else, for the duration of the block.

    MuJoCo prints its warnings from C straight to the process's standard error, so the notice cannot be
    filtered with :mod:`warnings` alone: the block's output on file descriptor 2 goes to a temporary file,
    and every line of it except the notice (and the blank line MuJoCo adds after it) is written back to
    standard error afterwards. Python warnings raised meanwhile are left alone. MuJoCo also appends each
    warning to ``MUJOCO_LOG.TXT`` in the working directory (233 kB after one evaluation); that log file is
    off inside the block, so warnings raised there reach standard error only.

    :param notice: a substring identifying the lines to drop
    """
    global _depth
    with _lock:
        if _depth:
            # Already inside an outer block, which does the filtering.
            yield
            return
        # MuJoCo writes to the C-level standard error, file descriptor 2, whatever sys.stderr is.
        stderr_fd = 2
        sys.stderr.flush()
        saved_fd = os.dup(stderr_fd)
        with tempfile.TemporaryFile(mode="w+b") as capture:
            os.dup2(capture.fileno(), stderr_fd)
            _depth += 1
            try:
                with warnings.catch_warnings(), _no_mujoco_log_file():
                    # A Python-level copy of the notice (should a MuJoCo release route it there) is dropped too.
                    warnings.filterwarnings("ignore", message=f".*{notice}.*")
                    yield
            finally:
                _depth -= 1
                sys.stderr.flush()
                os.dup2(saved_fd, stderr_fd)
                os.close(saved_fd)
                capture.seek(0)
                text = capture.read().decode(errors="replace")
        kept, skip_blank = [], False
        for line in text.splitlines(keepends=True):
            if notice in line:
                skip_blank = True
                continue
            if skip_blank and not line.strip():
                skip_blank = False
                continue
            skip_blank = False
            kept.append(line)
        if kept:
            sys.stderr.write("".join(kept))
            sys.stderr.flush()


@contextlib.contextmanager
def _no_mujoco_log_file() -> Iterator[None]:
    """Turn off MuJoCo's ``MUJOCO_LOG.TXT`` for the block (MuJoCo releases without a log configuration: no change)."""
    config_class = getattr(mujoco, "MjLogConfig", None)
    if config_class is None:
        yield
        return
    config = config_class.get()
    to_file = config.logto_file
    config.logto_file = False
    config.set()
    try:
        yield
    finally:
        config.logto_file = to_file
        config.set()
