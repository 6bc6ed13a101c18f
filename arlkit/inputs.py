"""Opening an input file without ever blocking on it.

``open()`` on a FIFO waits until another process opens it for writing, and a read from it
(or from a device such as ``/dev/zero``) may never end: an experiment file, a ``--tuned``
file, a results file, a problem file or a recording named by mistake (or by someone else)
would hang the command. :func:`open_input` opens with ``O_NONBLOCK`` (so opening a FIFO
returns at once) and accepts only a regular file, named in one line otherwise. Every reader
of a user-named file goes through it.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import BinaryIO

from arlkit.errors import ConfigError

__all__ = ["open_input", "file_kind"]


def file_kind(mode: int) -> str:
    """What a non-regular file is, for a message: ``"a FIFO"``, ``"a directory"``, ..."""
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def open_input(path: str | Path, what: str) -> BinaryIO:
    """``path`` opened for reading in binary, if it is a regular file. A FIFO, a device, a
    socket or a directory is a :class:`ConfigError` (``"{what} 'p' is a FIFO (named pipe),
    not a file"``); a missing or unreadable file raises the ``OSError`` (callers word it)."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise ConfigError(f"{what} {str(path)!r} is {file_kind(mode)}, not a file")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
