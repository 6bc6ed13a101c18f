"""Where a recording is written: a stream onto a temporary file beside the target, renamed
into place when the run ends (:class:`PendingFile`), and an application id Rerun accepts."""

from __future__ import annotations

import os
import stat
import uuid
import weakref
from pathlib import Path

from arlkit.errors import ArlkitError

__all__ = ["APPLICATION_ID", "PendingFile", "open_stream", "safe_application_id", "import_rerun"]

APPLICATION_ID = "arlkit"

#: What Rerun accepts in an application id without migrating it (rerun-sdk 0.41: ASCII letters,
#: digits, ``_ - space [ ] :``, no dots, at most 180 bytes; anything else is rewritten with a
#: warning on stderr).
_APP_ID_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_- []:")
_APP_ID_MAX = 180


def safe_application_id(text: str) -> str:
    """``text`` as an application id Rerun takes as it is: every other character becomes
    ``-`` and it is cut to 180 characters (empty: ``arlkit``)."""
    out = "".join(ch if ch in _APP_ID_CHARS else "-" for ch in str(text))[:_APP_ID_MAX]
    return out if out.strip() else APPLICATION_ID


def import_rerun():
    """The ``rerun`` module, imported when first needed (importing arlkit_viewer stays cheap)."""
    import rerun as rr

    return rr


class PendingFile:
    """Where a recording is written until it is complete: a temporary name beside the target
    (``.NAME.PID.N.tmp``), renamed over the target by :meth:`commit` when the run succeeded,
    deleted by :meth:`discard` otherwise, so a failed or interrupted run leaves the file that
    was there before untouched. A target that is a device (``/dev/null``) is written directly.
    The temporary file is deleted, if neither was called, when the object is collected or the
    interpreter exits (only ``kill -9`` leaves it, a readable recording up to its last step)."""

    _counter = 0

    def __init__(self, target: Path):
        self.target = target
        st = None
        try:
            st = os.stat(target)
        except OSError:
            pass
        if st is not None and not stat.S_ISREG(st.st_mode):
            if stat.S_ISDIR(st.st_mode):
                raise ArlkitError(f"cannot write recording {str(target)!r}: it is a folder")
            if not stat.S_ISCHR(st.st_mode):  # a FIFO would block until someone reads it
                raise ArlkitError(f"cannot write recording {str(target)!r}: it is not a regular file (a FIFO or "
                                  f"socket?)")
            self.path = target  # a device: nothing to replace, nothing to rename
            self._finalizer = None
            return
        PendingFile._counter += 1
        self.path = target.with_name(f".{target.name}.{os.getpid()}.{PendingFile._counter}.tmp")
        self._finalizer = weakref.finalize(self, _unlink_quietly, self.path)

    def commit(self):
        if self._finalizer is not None and self._finalizer.alive:
            self._finalizer.detach()
            try:
                os.replace(self.path, self.target)
            except OSError as err:
                _unlink_quietly(self.path)
                raise ArlkitError(f"cannot write recording {str(self.target)!r}: {err.strerror or err}") from None

    def discard(self):
        if self._finalizer is not None:
            self._finalizer()


def _unlink_quietly(path: Path):
    try:
        os.unlink(path)
    except OSError:
        pass


def open_stream(path, application_id: str, blueprint=None, recording_id=None):
    """A recording stream saving to a :class:`PendingFile` for ``path``: ``(stream, pending)``."""
    rr = import_rerun()
    if not str(path).strip():
        raise ArlkitError("cannot write a recording to an empty path; give a file name such as run.rrd")
    try:
        pending = PendingFile(Path(path))
    except ValueError as err:  # a NUL byte in the path
        raise ArlkitError(f"cannot write recording {str(path)!r}: {err}") from None
    try:  # fail here, with one readable line, rather than in Rerun's writer thread
        fd = os.open(pending.path, os.O_WRONLY | (0 if pending.path == pending.target else os.O_CREAT | os.O_EXCL),
                     0o666)
        try:
            os.write(fd, b"\0")  # a device that takes no data (/dev/full) fails here, not in Rerun
            if pending.path != pending.target:
                os.ftruncate(fd, 0)
        finally:
            os.close(fd)
    except (OSError, ValueError) as err:  # ValueError: a NUL byte in the path
        pending.discard()
        raise ArlkitError(f"cannot write recording {str(path)!r}: {getattr(err, 'strerror', None) or err}") from None
    rec = rr.RecordingStream(safe_application_id(application_id), recording_id=recording_id or uuid.uuid4())
    try:
        rec.save(os.fspath(pending.path), default_blueprint=blueprint)
    except RuntimeError as err:  # Rerun's writer: e.g. /dev/full, "No space left on device"
        pending.discard()
        raise ArlkitError(f"cannot write recording {str(path)!r}: {_rerun_reason(err)}") from None
    return rec, pending


def _rerun_reason(err: BaseException) -> str:
    text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    return text.rsplit("Failed to write: ", 1)[-1]
