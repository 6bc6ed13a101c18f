"""The result store: an append-only ``runs.jsonl``, one record per key, locked while open.

Each finished run is appended as one line with a single ``write`` and fsynced before the
next, so an interrupt, a crash or ``kill -9`` loses no finished run; a line cut off by a
crash is dropped (the file is truncated to its complete lines) when the store next opens.
A key is never written twice. While a store is open it holds an exclusive lock on
``runs.jsonl.lock`` beside the file (a separate file, so that ``--fresh`` can rename
``runs.jsonl`` while holding the lock): a second ``arlkit reproduce`` on the same folder,
with or without ``--fresh``, stops with one line and touches nothing. ``--fresh`` moves the
old file to a backup name that is never reused (``runs.DATE-TIME.jsonl.old``, then
``runs.DATE-TIME-2.jsonl.old``, ...), so two quick ``--fresh`` starts lose no finished run.
"""

from __future__ import annotations

import json
import math
import os
import stat
import time
from pathlib import Path
from typing import Iterable

from arlkit.errors import ArlkitError, ConfigError
from arlkit.experiments.files import claim_folder, os_error
from arlkit.experiments.jsonl import parse_records
from arlkit.experiments.plan import Cell

__all__ = ["ResultStore", "check_compatible", "backup_name"]

# Indirection for the fault tests (a full disk is simulated by replacing it).
_write = os.write


def _non_finite(value, path="") -> str | None:
    """The path of the first non-finite float inside ``value`` (None if all are finite)."""
    if isinstance(value, float):
        return None if math.isfinite(value) else (path or "value")
    if isinstance(value, dict):
        for k, v in value.items():
            bad = _non_finite(v, f"{path}.{k}" if path else str(k))
            if bad:
                return bad
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            bad = _non_finite(v, f"{path}[{i}]")
            if bad:
                return bad
    return None


def backup_name(folder: Path, stem: str, suffix: str, stamp: str) -> Path:
    """A name in ``folder`` that does not exist yet: ``stem.STAMP.suffix``, then ``-2``, ..."""
    for n in range(1, 100000):
        p = folder / (f"{stem}.{stamp}.{suffix}" if n == 1 else f"{stem}.{stamp}-{n}.{suffix}")
        if not p.exists() and not p.is_symlink():
            return p
    raise ArlkitError(f"{folder}: too many backups named {stem}.{stamp}*.{suffix}")


def _move_aside(src: Path, dst: Path):
    """Rename ``src`` to ``dst`` without ever replacing an existing ``dst``."""
    try:
        os.link(src, dst)  # fails if dst exists: nothing is overwritten
    except FileExistsError:
        raise ArlkitError(f"backup {dst} appeared while moving {src} aside; try again") from None
    except OSError:  # no hard links here (some file systems): the lock makes exists+rename safe
        if dst.exists():
            raise ArlkitError(f"backup {dst} appeared while moving {src} aside; try again") from None
        os.rename(src, dst)
        return
    os.unlink(src)


class ResultStore:
    """An append-only JSONL file of run records, one per key, locked while open.

    ``records`` maps each key on file to its record. ``duplicates`` counts repeated keys
    found when loading (never written by arlkit). ``backups`` lists the files ``fresh``
    moved aside.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.records: dict[str, dict] = {}
        self.duplicates = 0
        self.backups: list[Path] = []
        self._fd: int | None = None
        self._lock_fh = None

    @property
    def lock_path(self) -> Path:
        return self.path.with_name(self.path.name + ".lock")

    def open(self, *, fresh: bool = False, also_move: Iterable[str] = ()) -> "ResultStore":
        """Lock, optionally move the old file (and the files named in ``also_move``) aside,
        and load the records."""
        # runs.jsonl is appended to, never replaced: a folder holding only it may be adopted
        folder = claim_folder(self.path.parent, "the results folder", may_hold=(self.path.name, self.lock_path.name))
        try:
            self._lock()
            if fresh:
                self._move_old(folder, also_move)
            if self.path.is_dir():
                raise ArlkitError(f"{self.path} is a directory, not a results file")
            try:  # O_NONBLOCK: a FIFO at the path opens at once, and is refused below
                self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_APPEND | getattr(os, "O_NONBLOCK", 0),
                                   0o666)
            except OSError as err:
                raise os_error(err, f"open {self.path} for writing") from None
            mode = os.fstat(self._fd).st_mode
            if not stat.S_ISREG(mode):
                from arlkit.inputs import file_kind

                raise ArlkitError(f"{self.path} is {file_kind(mode)}, not a results file")
            os.set_blocking(self._fd, True)
            self._load()
        except BaseException:
            self.close()
            raise
        return self

    def _lock(self):
        try:
            fh = open(self.lock_path, "a+b")
        except IsADirectoryError:
            raise ArlkitError(f"{self.lock_path} is a directory, not a lock file") from None
        except OSError as err:
            raise os_error(err, f"create the lock file {self.lock_path}") from None
        try:
            import fcntl
        except ImportError:  # no fcntl (Windows): no lock
            self._lock_fh = fh
            return
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            raise ArlkitError(f"{self.path} is being written by another process (another 'arlkit reproduce' "
                              f"with the same --out?); wait for it to finish, or use another --out") from None
        except OSError as err:
            fh.close()
            raise os_error(err, f"lock {self.lock_path}") from None
        self._lock_fh = fh

    def _move_old(self, folder: Path, also_move: Iterable[str]):
        """Move ``runs.jsonl`` and every file matching a pattern of ``also_move`` aside
        (each whether or not the other exists: a folder can hold a report and no runs)."""
        from arlkit.experiments.files import MARKER

        stamp = time.strftime("%Y%m%d-%H%M%S")
        keep = {self.path.name, self.lock_path.name, MARKER}
        others = sorted({p for pattern in also_move for p in folder.glob(pattern)
                         if p.name not in keep and not p.name.endswith(".old") and p.is_file()
                         and not p.is_symlink()})
        try:
            if self.path.exists():
                stem, _, suffix = self.path.name.partition(".")
                dst = backup_name(folder, stem, f"{suffix}.old" if suffix else "old", stamp)
                _move_aside(self.path, dst)
                self.backups.append(dst)
            for src in others:  # e.g. experiment.json, kept beside its runs
                s, _, x = src.name.rpartition(".")
                other = backup_name(folder, s or src.name, f"{x}.old" if s else "old", stamp)
                _move_aside(src, other)
                self.backups.append(other)
        except OSError as err:
            raise os_error(err, f"move {self.path} aside") from None

    def _load(self):
        try:
            size = os.fstat(self._fd).st_size
            data = os.pread(self._fd, size, 0) if size else b""
        except OSError as err:
            raise os_error(err, f"read {self.path}") from None
        contents = parse_records(data, str(self.path))
        self.records = dict(contents.records)
        self.duplicates = contents.duplicates
        if contents.complete_bytes < len(data):  # drop a line cut off by a crash
            try:
                os.ftruncate(self._fd, contents.complete_bytes)
                os.fsync(self._fd)
            except OSError as err:
                raise os_error(err, f"truncate the cut-off last line of {self.path}") from None

    def append(self, record: dict):
        """Write one finished run (skipped if its key is already on file)."""
        key = record["key"]
        if key in self.records:  # never write a key twice
            return
        bad = _non_finite(record)
        if bad:
            raise ArlkitError(f"run {key!r}: {bad} is not a finite number; the record was not written "
                              f"(rewards or query cost too large for float64?)")
        try:
            line = (json.dumps(record, sort_keys=True, allow_nan=False) + "\n").encode()
        except (TypeError, ValueError) as err:
            raise ArlkitError(f"run {key!r}: the record cannot be written as JSON: {err}") from None
        size = os.fstat(self._fd).st_size
        try:
            view = memoryview(line)
            while view:
                view = view[_write(self._fd, view):]
            os.fsync(self._fd)
        except OSError as err:
            try:  # leave only complete records behind
                os.ftruncate(self._fd, size)
            except OSError:
                pass
            raise os_error(err, f"append run {key!r} to {self.path} ({len(self.records)} finished runs "
                                f"are kept)") from None
        self.records[key] = record

    def close(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if self._lock_fh is not None:
            self._lock_fh.close()  # releases the lock
            self._lock_fh = None

    def __enter__(self):
        return self if self._fd is not None else self.open()

    def __exit__(self, *exc):
        self.close()


def check_compatible(records: dict, cells: Iterable[Cell], where: str | Path):
    """Every finished record must match the cell that now has its key."""
    for c in cells:
        rec = records.get(c.key)
        if rec is None:
            continue
        for field, want in c.fingerprint().items():
            have = rec.get(field)
            if have != want:
                raise ConfigError(
                    f"{where}: run {c.key!r} was recorded with {field}={have!r} but the experiment now "
                    f"gives {field}={want!r}; write to another --out, or pass --fresh to start over")
