"""Worker processes that end when the process that started them dies.

Every command with ``--workers`` (``reproduce``, ``run --seeds``, ``evaluate``) runs its
jobs in a process pool started through the forkserver (:mod:`arlkit.workers`): the main process starts the forkserver, which forks the workers. By design the
forkserver lives as long as any worker, and a worker blocked on its task queue lives forever
(it holds both ends of the queue's pipe), so a ``kill -9`` of the main process used to leave
the forkserver, the resource tracker and every worker running. Two mechanisms end them:

* :func:`die_with_parent`: on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` makes the kernel
  kill this process when its parent dies. The forkserver sets it at start-up (it is started
  with :mod:`arlkit.workers.forkserver_guard` preloaded), so it dies with the main
  process; each worker sets it in its initializer, so it dies with the forkserver (or, with
  the spawn start method, with the main process). The resource tracker then sees the end of
  its pipe and exits by itself.
* :func:`watch_process`: a daemon thread that ends this process when a given process is gone
  (polled every ``interval`` seconds): the portable fallback where ``prctl`` does not exist.
  The compiled search releases the GIL, so the thread runs during a search too.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

__all__ = ["die_with_parent", "watch_process", "process_alive"]

_PR_SET_PDEATHSIG = 1


def die_with_parent(sig: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent dies (Linux only;
    returns whether it could). If the parent is already gone, exit now."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        ok = libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False
    if ok and os.getppid() == 1:  # the parent died before the request: nobody will signal us
        os._exit(1)
    return ok


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[0] != b"Z"
    except (OSError, IndexError):
        return True  # no /proc: trust kill()


def watch_process(pid: int, interval: float = 1.0) -> threading.Thread:
    """Exit this process (status 1, no clean-up) as soon as process ``pid`` is gone."""
    def watch():
        while process_alive(pid):
            time.sleep(interval)
        os._exit(1)

    thread = threading.Thread(target=watch, name=f"arlkit-watch-{pid}", daemon=True)
    thread.start()
    return thread
