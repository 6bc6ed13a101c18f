"""Numba's on-disk cache, made to treat a damaged file as a cache miss.

Every compiled kernel is cached by numba next to its module (``__pycache__/*.nbi`` index
and ``*.nbc`` data files; for the composed search kernel, in arlkit's cache folder). Numba
writes them atomically, but a file truncated by a full disk, overwritten, or copied half-way
between machines makes numba raise from deep inside its loader (``UnpicklingError``,
``EOFError``, ...) on the first call of the function, long after the import. :func:`install`
wraps the two places numba reads those files, so that a read that fails in any way is a miss:
the function is compiled afresh, its files are rewritten, and one warning names the file.

Processes that start on a cold cache at once (``--workers``, Ray, a test run's workers)
would each compile the same kernel, several seconds of CPU each: :func:`first_compile_lock`
lets one of them compile it while the others wait and then load its machine code.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from pathlib import Path

__all__ = ["install", "cache_root", "first_compile_lock"]


def cache_root() -> Path:
    """arlkit's cache folder: ``$ARLKIT_CACHE_DIR``, else ``$XDG_CACHE_HOME/arlkit`` or
    ``~/.cache/arlkit``."""
    return Path(os.environ.get("ARLKIT_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "arlkit"))


def first_compile_lock(name: str, *dispatchers):
    """The context to call cached numba functions in for the first time: while any of
    ``dispatchers`` has nothing compiled (or loaded from its cache) in this process, an
    exclusive lock on ``locks/<name>.lock`` in :func:`cache_root`, so that of several
    processes calling them at once on a cold cache one compiles and the others then load
    what it wrote; afterwards nothing (the file's path is not even formed).
    Waiting is interruptible (Ctrl-C), and a lock goes with the process holding it. Where
    the file cannot be created or locked (no fcntl on Windows, a read-only folder, a file
    system without locks) the call goes ahead unlocked."""
    if all(getattr(d, "signatures", True) for d in dispatchers):
        return contextlib.nullcontext()
    return _locked(cache_root() / "locks" / f"{name}.lock")


@contextlib.contextmanager
def _locked(path: Path):
    try:
        import fcntl
        path.parent.mkdir(parents=True, exist_ok=True)
        # non-blocking open: a FIFO put in the file's place fails here instead of hanging
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_NONBLOCK, 0o644)
    except (ImportError, OSError):
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:
            pass
        yield
    finally:
        os.close(fd)


_warned: set[str] = set()


def _warn(path: str, err: Exception) -> None:
    if path in _warned:  # the load and the save that follows it both read the damaged index
        return
    _warned.add(path)
    warnings.warn(f"arlkit: numba's cache file {path} could not be read ({type(err).__name__}: {err}); "
                  f"compiling afresh", RuntimeWarning, stacklevel=3)


def install() -> None:
    """Guard numba's cache reads (idempotent; does nothing if numba's internals moved)."""
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover - numba is a base dependency
        return
    index_file, cache = getattr(caching, "IndexDataCacheFile", None), getattr(caching, "Cache", None)
    if index_file is None or cache is None or getattr(cache, "_arlkit_guarded", False):
        return
    if not (hasattr(index_file, "_load_index") and hasattr(cache, "load_overload")):
        return
    load_index, load_overload = index_file._load_index, cache.load_overload

    def _load_index(self):
        # also read when numba saves a fresh entry: a damaged index is then replaced
        try:
            return load_index(self)
        except Exception as err:
            _warn(self._index_path, err)
            return {}

    def _load_overload(self, sig, target_context):
        try:
            return load_overload(self, sig, target_context)
        except Exception as err:
            _warn(getattr(getattr(self, "_cache_file", None), "_index_path", self._name), err)
            return None

    index_file._load_index = _load_index
    cache.load_overload = _load_overload
    cache._arlkit_guarded = True
