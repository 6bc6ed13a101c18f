"""Running an experiment's cells: in this process, in local worker processes, or on Ray.

Results depend only on each run's cell, so they are identical whichever executor and number
of workers produced them; ``on_result`` is called in this process as each run finishes (the
caller appends it to the :class:`~arlkit.experiments.store.ResultStore`).

Interruption: Ctrl-C (SIGINT) and SIGTERM stop the workers at once and keep every finished
run. Local workers also die when the main process is killed outright (``kill -9``; see
:mod:`arlkit.workers.parentwatch`). Under Ray the driver keeps Ray's own processes out
of the terminal's Ctrl-C (SIGINT is blocked while Ray starts them) and shuts Ray down itself;
what a killed driver leaves behind is described in ``docs/experiments.md``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import signal
import socket
import sys
import threading
from typing import Callable

from arlkit.errors import ArlkitError, ConfigError
from arlkit.experiments.execute import execute_cell
from arlkit.experiments.plan import Cell

__all__ = ["execute_cells", "EXECUTORS", "RunFailed", "Progress", "ray_address", "RAY_TIMEOUT_S"]

EXECUTORS = ("local", "ray")
#: Seconds to wait for a Ray cluster named by ``RAY_ADDRESS`` (``ARLKIT_RAY_TIMEOUT`` overrides).
RAY_TIMEOUT_S = 30.0


class RunFailed(ArlkitError):
    """A run raised an exception; the runs finished before it are kept."""


def _failure(cell: Cell, err: BaseException) -> RunFailed:
    if isinstance(err, ArlkitError):  # already one line naming the problem
        text = str(err).splitlines()[0] if str(err) else type(err).__name__
        return RunFailed(text if cell.key in text else f"run {cell.key!r}: {text}")
    first = (str(err).strip().splitlines() or [""])[0]
    return RunFailed(f"run {cell.key!r} failed: {type(err).__name__}: {first}")


def execute_cells(cells: list[Cell], *, on_result: Callable[[dict], None], executor: str = "local",
                  workers: int = 1) -> None:
    """Run ``cells``, calling ``on_result(record)`` in this process as each finishes."""
    if executor not in EXECUTORS:
        raise ConfigError(f"--executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    from arlkit.limits import MAX_WORKERS

    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise ConfigError(f"--workers must be an integer 1..{MAX_WORKERS}, got {workers!r}")
    if not cells:
        return
    if executor == "ray":
        return _execute_ray(cells, on_result, workers)
    if workers == 1:
        for c in cells:
            try:
                rec = execute_cell(c.to_dict())
            except Exception as err:
                raise _failure(c, err) from err
            on_result(rec)
        return
    _execute_pool(cells, on_result, workers)


# --- local worker processes -----------------------------------------------------------------
def _execute_pool(cells, on_result, workers):
    from concurrent.futures import FIRST_COMPLETED, wait

    from arlkit.workers import process_pool

    pending = {}
    queue = list(reversed(cells))
    with process_pool(min(workers, len(cells))) as pool:
        try:
            while queue or pending:
                while queue and len(pending) < 2 * workers:
                    c = queue.pop()
                    pending[pool.submit(execute_cell, c.to_dict())] = c
                done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                for fut in done:
                    c = pending.pop(fut)
                    try:
                        rec = fut.result()
                    except Exception as err:
                        raise _failure(c, err) from err
                    on_result(rec)
        except BaseException:  # interrupted or failed: the pool stops its workers; keep what was recorded
            for f in pending:
                f.cancel()
            raise


# --- Ray ------------------------------------------------------------------------------------
_HOST_PORT = re.compile(r"^(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.\-_]*):(?P<port>\d{1,5})$")


def ray_address(text: str) -> tuple[str, int] | None:
    """The ``(host, port)`` a ``RAY_ADDRESS`` names (None for ``auto``); a malformed
    address is a ConfigError saying which forms are accepted."""
    address = text.strip()
    if address == "auto":
        return None
    rest = address[len("ray://"):] if address.startswith("ray://") else address
    m = _HOST_PORT.match(rest)
    if m and 1 <= int(m.group("port")) <= 65535:
        return m.group("host").strip("[]"), int(m.group("port"))
    raise ConfigError(f"RAY_ADDRESS={text!r} is not a Ray address: use HOST:PORT, ray://HOST:PORT or auto "
                      f"(or unset it to start a local Ray)")


def _ray_timeout() -> float:
    raw = os.environ.get("ARLKIT_RAY_TIMEOUT")
    if raw is None:
        return RAY_TIMEOUT_S
    try:
        value = float(raw)
    except ValueError:
        value = -1.0
    if not 0 < value < 1e6:
        raise ConfigError(f"ARLKIT_RAY_TIMEOUT must be a number of seconds > 0, got {raw!r}")
    return value


@contextlib.contextmanager
def _sigint_blocked():
    """Block SIGINT in this thread; processes started meanwhile inherit the mask, so the
    terminal's Ctrl-C reaches only this driver, which then shuts Ray down. A Ctrl-C that
    arrives meanwhile is delivered when the block ends."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def _deadline(seconds: float, message: str, stderr_fd: int):
    """Give up (one line on ``stderr_fd``, exit 2) if the body has not finished after
    ``seconds``: a Ray connection can hang inside C++ code that no Python exception
    interrupts. Runs already finished are on disk (the store fsyncs each one)."""
    done = threading.Event()

    def expire():
        if not done.wait(seconds):
            try:
                os.write(stderr_fd, f"arlkit: error: {message}\n".encode())
            finally:
                os._exit(2)

    t = threading.Thread(target=expire, name="arlkit-ray-deadline", daemon=True)
    t.start()
    try:
        yield
    finally:
        done.set()


@contextlib.contextmanager
def _stderr_aside(prefix: str):
    """Send this process's file descriptor 2 to a log file while connecting: Ray's C++
    client prints a warning a second while it retries. Yields the original stderr's fd and
    the log's path."""
    import tempfile

    fd, log = tempfile.mkstemp(prefix=prefix, suffix=".log")
    sys.stderr.flush()
    saved = os.dup(2)
    os.dup2(fd, 2)
    os.close(fd)
    try:
        yield saved, log
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)


def _ray_init(ray, workers: int):
    address = os.environ.get("RAY_ADDRESS", "").strip()
    kwargs = {"log_to_driver": False, "logging_level": logging.WARNING}
    # Ray installs C-level SIGTERM (and crash) handlers that print a C++ backtrace; ours
    # (SIGTERM stops a reproduce like Ctrl-C) go back in place after ray.init.
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    timeout = _ray_timeout()
    try:
        if address and address != "local":
            target = ray_address(address)
            if target is not None:
                try:
                    socket.create_connection(target, timeout=min(timeout, 10.0)).close()
                except OSError as err:
                    reason = "timed out" if isinstance(err, socket.timeout) else (err.strerror or str(err))
                    raise ArlkitError(f"--executor ray: cannot reach the Ray cluster at RAY_ADDRESS={address!r} "
                                      f"({reason}); start it, fix RAY_ADDRESS, or unset it to run a local Ray"
                                      ) from None
            with _stderr_aside("arlkit-ray-connect-") as (stderr_fd, log):
                try:
                    with _sigint_blocked(), _deadline(
                            timeout, f"--executor ray: no answer from the Ray cluster at RAY_ADDRESS={address!r} "
                                     f"within {timeout:g} s (is it a Ray cluster? Ray's messages: {log})", stderr_fd):
                        ray.init(address=address, **kwargs)
                finally:  # (after a timeout the process is gone and the log stays, as the message says)
                    os.unlink(log)
        else:
            with _sigint_blocked():
                ray.init(num_cpus=workers, include_dashboard=False, **kwargs)
    except ArlkitError:
        raise
    except Exception as err:
        with contextlib.suppress(Exception):
            ray.shutdown()
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        where = f"connect to RAY_ADDRESS={address!r}" if address and address != "local" else "start a local Ray"
        raise ArlkitError(f"--executor ray: could not {where}: {first}") from None
    except BaseException as err:  # Ctrl-C or SIGTERM while Ray starts: do not leave half a Ray behind
        with _sigint_blocked():
            ray.shutdown()
        if isinstance(err, SystemExit):  # Ray's own SIGTERM handler (active during ray.init) exits
            if err.code == signal.SIGTERM:
                raise KeyboardInterrupt from None
            raise ArlkitError(f"--executor ray: Ray exited while starting (status {err.code})") from None
        raise
    finally:
        if threading.current_thread() is threading.main_thread():
            for s, h in saved.items():
                if h is not None:
                    signal.signal(s, h)


def _execute_ray(cells, on_result, workers):
    try:
        import ray
    except ImportError:
        raise ConfigError("--executor ray needs Ray: pip install 'arlkit[ray]'") from None
    started_here = False
    if not ray.is_initialized():
        _ray_init(ray, workers)
        started_here = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(execute_cell)
        capacity = max(1, int(ray.cluster_resources().get("CPU", workers)))
        pending = {}
        queue = list(reversed(cells))
        # No ray.cancel of the pending tasks on the way out: a force-cancel racing a task that
        # just finished aborts Ray's core worker ("Tried to complete task that was not pending",
        # exit 1, seen in CI with Ray 2.x), and it is not needed: ray.shutdown stops a local
        # Ray's workers, and a cluster kills a job's workers when its driver disconnects.
        while queue or pending:
            while queue and len(pending) < 2 * capacity:
                c = queue.pop()
                pending[remote.remote(c.to_dict())] = c
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                c = pending.pop(ref)
                try:
                    rec = ray.get(ref)
                except Exception as err:
                    raise _failure(c, getattr(err, "cause", None) or err) from err
                on_result(rec)
    finally:
        if started_here:
            with _sigint_blocked():
                ray.shutdown()


# --- progress -------------------------------------------------------------------------------
class Progress:
    """A tqdm bar weighted by estimated cost (steps x simulations), so that its ETA means
    something when runs differ in cost; the description counts finished runs."""

    def __init__(self, cells: list[Cell], *, done: int, total: int, enabled: bool | None):
        import shutil

        from tqdm import tqdm

        self.weights = {c.key: c.weight for c in cells}
        self.done, self.total = done, total
        size = shutil.get_terminal_size(fallback=(100, 20))
        cols = size.columns
        # enabled=None: show the bar only on a terminal (tqdm's disable=None).
        self.bar = tqdm(total=sum(self.weights.values()) or 1, file=sys.stderr,
                        disable=None if enabled is None else not enabled, ncols=cols if cols >= 40 else 100,
                        nrows=size.lines if size.lines >= 2 else 20,
                        bar_format="{desc} {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]",
                        desc=self._desc(), leave=True)

    def _desc(self):
        return f"runs {self.done}/{self.total}"

    def update(self, record: dict):
        self.done += 1
        self.bar.set_description_str(self._desc(), refresh=False)
        self.bar.update(self.weights.get(record["key"], 0.0))

    def close(self):
        self.bar.close()
