"""The files experiments read and write, with one-line errors.

Inputs (experiment files, ``--tuned`` files, ``experiment.json``) are read by
:func:`read_text` and :func:`loads_json`, which turn every way a file can be wrong (missing,
a directory, unreadable, binary, not UTF-8, too large, malformed or too deeply nested JSON,
duplicate keys, ``NaN``/``Infinity``) into an :class:`~arlkit.errors.ConfigError` naming the
file. Outputs go through :func:`write_text_atomic`: the text is written to a temporary file
in the same folder and renamed over the target, so a kill mid-write never leaves half a
file, and a symbolic link at the target is replaced rather than written through.
:func:`output_path` confines every output name to its folder (a name taken from a results
file cannot be ``../../x``). :func:`os_error` words an ``OSError`` (read-only folder, full
disk) as one line.
"""

from __future__ import annotations

import errno
import itertools
import json
import math
import os
import re
from pathlib import Path
from typing import Any

from arlkit.errors import ArlkitError, ConfigError

__all__ = ["one_line", "key_text", "read_text", "loads_json", "dumps_json", "write_text_atomic", "output_path",
           "safe_stem", "ensure_folder", "claim_folder", "is_arlkit_folder", "os_error", "MAX_INPUT_BYTES", "MARKER"]

#: The empty file arlkit writes into every output folder it creates or adopts: its presence
#: says that the folder's files are arlkit's own, which ``--fresh`` and a report may replace.
MARKER = ".arlkit-results"

#: The largest experiment, ``--tuned`` or ``experiment.json`` file read (results files,
#: ``runs.jsonl``, are not bounded: they grow with the runs).
MAX_INPUT_BYTES = 16 * 1024 * 1024

_counter = itertools.count()


# Every character str.splitlines() breaks a line at.
_BREAKS = frozenset("\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029")
_PLAIN_KEY = re.compile(r"^[A-Za-z0-9_.+\-]+$")


def one_line(text: str) -> str:
    """``text`` with every line break written as an escape, so that it prints as one line."""
    return "".join(repr(c)[1:-1] if c in _BREAKS else c for c in str(text))


def key_text(key) -> str:
    """A key as it appears in a message: as is when plain (``runs``), else quoted (``'a b'``)."""
    return key if isinstance(key, str) and _PLAIN_KEY.match(key) else repr(key)


def os_error(err: OSError, doing: str) -> ArlkitError:
    """One line for an ``OSError`` while ``doing`` (``"write /x/report.md"``)."""
    reason = err.strerror or type(err).__name__
    hint = ""
    if err.errno in (errno.EACCES, errno.EPERM):
        hint = " (is the folder read-only?)"
    elif err.errno in (errno.ENOSPC, errno.EDQUOT):
        hint = " (the disk is full)"
    return ArlkitError(f"cannot {doing}: {reason}{hint}")


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of a small input file, or a ConfigError naming ``what`` and the path."""
    from arlkit.inputs import open_input

    p = Path(path)
    try:
        with open_input(p, what) as fh:  # a FIFO or a device is refused, never waited on
            data = fh.read(MAX_INPUT_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError(f"{what} {str(p)!r} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"{what} {str(p)!r} is a directory, not a file") from None
    except OSError as err:
        raise ConfigError(f"cannot read {what} {str(p)!r}: {err.strerror or type(err).__name__}") from None
    if len(data) > MAX_INPUT_BYTES:
        raise ConfigError(f"{what} {str(p)!r} is larger than {MAX_INPUT_BYTES // (1024 * 1024)} MB")
    if b"\0" in data:
        raise ConfigError(f"{what} {str(p)!r} is a binary file, not text")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(f"{what} {str(p)!r} is not UTF-8 text (byte {err.start})") from None


def _no_constants(name: str):
    raise ValueError(f"{name} is not a finite number")


def _pairs(pairs: list) -> dict:
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def loads_json(text: str | bytes, where: str, *, allow_nan: bool = False) -> Any:
    """Parse JSON strictly: no duplicate keys, no ``NaN``/``Infinity`` (unless
    ``allow_nan``); errors name ``where``."""
    try:
        return json.loads(text, parse_constant=None if allow_nan else _no_constants, object_pairs_hook=_pairs)
    except RecursionError:
        raise ConfigError(f"{where}: nested too deeply") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"{where}: not UTF-8 text (byte {err.start})") from None
    except json.JSONDecodeError as err:
        raise ConfigError(f"{where}: not valid JSON: {err.msg} (line {err.lineno}, column {err.colno})") from None
    except ValueError as err:  # from the hooks above, or an integer of thousands of digits
        text = (str(err).splitlines() or [""])[0]
        if "integer string conversion" in text:
            text = "an integer has more digits than any valid value"
        raise ConfigError(f"{where}: {text}") from None


def _nan_to_null(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _nan_to_null(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_nan_to_null(v) for v in value]
    return value


def dumps_json(value: Any, indent: int | None = 2) -> str:
    """Standard JSON (NaN and infinities written as ``null``, which every reader accepts)."""
    return json.dumps(_nan_to_null(value), indent=indent, allow_nan=False, default=float)


_UNSAFE = re.compile(r"[^A-Za-z0-9._+\-]")


def safe_stem(name: str, fallback: str = "report") -> str:
    """A file-name stem made from ``name``: only letters, digits and ``._+-``, no leading dot."""
    stem = _UNSAFE.sub("_", str(name)).lstrip(".")[:100]
    return stem or fallback


def output_path(folder: Path, name: str) -> Path:
    """``folder / name`` where ``name`` must be a plain file name (no folder part)."""
    if not name or name in (".", "..") or Path(name).name != name or "/" in name or "\\" in name:
        raise ArlkitError(f"refusing to write {name!r}: an output name must be a plain file name inside {folder}")
    return Path(folder) / name


def ensure_folder(path: str | Path, what: str = "--out") -> Path:
    """Create the output folder ``path`` (and its parents), or say in one line why not."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{what} {str(p)!r} is a file, not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise ConfigError(f"{what} {str(p)!r}: a part of that path is a file, not a folder") from None
    except OSError as err:
        raise os_error(err, f"create the folder {str(p)!r}") from None
    return p


def _wrote_experiment_json(folder: Path) -> bool:
    """Whether ``folder/experiment.json`` is one ``arlkit reproduce`` wrote (results folders
    from before the marker existed, such as the committed ``docs/results/*``)."""
    path = folder / "experiment.json"
    if not path.is_file():
        return False
    try:
        data = loads_json(read_text(path, "experiment.json"), str(path))
    except ConfigError:
        return False
    return isinstance(data, dict) and {"experiment", "budget", "provenance"} <= set(data)


def is_arlkit_folder(folder: str | Path) -> bool:
    """Whether ``folder`` carries arlkit's :data:`MARKER` (or an ``experiment.json`` arlkit wrote)."""
    folder = Path(folder)
    marker = folder / MARKER
    return (marker.is_file() and not marker.is_symlink()) or _wrote_experiment_json(folder)


def claim_folder(path: str | Path, what: str = "--out", *, may_hold: tuple[str, ...] = (),
                 check_only: bool = False) -> Path:
    """The output folder ``path``, made arlkit's: created (with :data:`MARKER`) when missing;
    an existing folder must carry the marker, or be empty but for the names in ``may_hold``
    (then the marker is added). Any other folder holds files a person put there, which arlkit
    would replace: refused with one line naming some of them. ``check_only`` creates and
    writes nothing (``--dry-run``)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{what} {str(p)!r} is a file, not a folder")
    if p.is_dir() and not is_arlkit_folder(p):
        try:
            others = sorted(e.name for e in os.scandir(p) if e.name not in may_hold)
        except OSError as err:
            raise os_error(err, f"list the folder {str(p)!r}") from None
        if others:
            listed = ", ".join(repr(n) for n in others[:3])
            if len(others) > 3:
                listed += f" and {len(others) - 3} more"
            raise ConfigError(f"{what} {str(p)!r} holds files arlkit did not write ({listed}); refusing to write "
                              f"there: give a new or empty folder, or an arlkit results folder")
    if check_only:
        return p
    ensure_folder(p, what)
    marker = p / MARKER
    if not (marker.is_file() or marker.is_symlink() or _wrote_experiment_json(p)):
        try:
            os.close(os.open(marker, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:  # another arlkit claimed it meanwhile
            pass
        except OSError as err:
            raise os_error(err, f"write {marker}") from None
    return p


def write_text_atomic(folder: str | Path, name: str, text: str, *, sync: bool = False) -> Path:
    """Write ``text`` to ``folder/name`` atomically (a temporary file renamed over it)."""
    folder = Path(folder)
    target = output_path(folder, name)
    tmp = folder / f".{name}.{os.getpid()}.{next(_counter)}.tmp"
    data = text.encode("utf-8")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            if sync:
                os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, target)
    except OSError as err:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise os_error(err, f"write {target}") from None
    return target
