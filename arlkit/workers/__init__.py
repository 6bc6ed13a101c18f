"""Local worker processes for every command with ``--workers``: a process pool whose workers
ignore Ctrl-C (the main process handles it) and die with the main process, even after a
``kill -9`` of it (:mod:`arlkit.workers.parentwatch`).

:func:`process_pool` gives the pool (``reproduce`` feeds it cells as they finish);
:func:`map_jobs` is ``[fn(job) for job in jobs]`` over it, in the jobs' order (``run --seeds``,
``evaluate``, the demo). Results never depend on the number of workers: each job carries its
own seed.
"""

from __future__ import annotations

import contextlib
import os
import signal
from typing import Callable, Iterator

__all__ = ["process_pool", "map_jobs", "unguarded_main_call"]


def _worker_init(main_pid: int):
    from arlkit.workers.parentwatch import die_with_parent, watch_process

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    die_with_parent()  # the parent is the forkserver (or, with spawn, the main process)
    watch_process(main_pid)  # and wherever prctl does not exist


def _mp_context():
    import multiprocessing as mp

    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        # Only takes effect if the forkserver is not running yet; the workers' own guards
        # cover the case where it is.
        ctx.set_forkserver_preload(["__main__", "arlkit.workers.forkserver_guard"])
        return ctx
    return mp.get_context("spawn")


def _is_main_guard(node) -> bool:
    """Whether ``node`` is ``if __name__ == "__main__":`` (either way round)."""
    import ast

    if not isinstance(node, ast.If) or not isinstance(node.test, ast.Compare) or len(node.test.ops) != 1:
        return False
    if not isinstance(node.test.ops[0], ast.Eq):
        return False
    sides = [node.test.left, *node.test.comparators]
    return (any(isinstance(x, ast.Name) and x.id == "__name__" for x in sides)
            and any(isinstance(x, ast.Constant) and x.value == "__main__" for x in sides))


def unguarded_main_call() -> tuple[str, int] | None:
    """``(script, line)`` if this call comes from the top-level code of the ``__main__`` script
    outside an ``if __name__ == "__main__":`` block, else ``None``.

    A worker started by forkserver or spawn (the start methods that do not fork a process
    holding threads and numba's state) imports the main script again; its unguarded code then
    starts a pool of its own while the worker is still starting, which multiprocessing ends in
    a long RuntimeError and the parent in a BrokenProcessPool."""
    import ast
    import sys

    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if not path or not os.path.isfile(path):  # python -c, an interactive session, a notebook
        return None
    frame = sys._getframe(1)
    while frame is not None and not (frame.f_code.co_name == "<module>" and frame.f_globals is vars(main)):
        frame = frame.f_back
    if frame is None:
        return None
    try:
        with open(path, "rb") as fh:
            tree = ast.parse(fh.read())
    except (OSError, SyntaxError, ValueError):
        return None
    line = frame.f_lineno
    for node in tree.body:
        if _is_main_guard(node) and node.lineno <= line <= (node.end_lineno or node.lineno):
            return None
    return path, line


@contextlib.contextmanager
def process_pool(workers: int) -> Iterator:
    """A ``ProcessPoolExecutor`` of ``workers`` guarded processes. On a clean exit the pool
    is shut down normally; on an exception (Ctrl-C, a failed job) its workers are stopped at
    once and the exception propagates. Called from a script's top-level code without a main
    guard it is one :class:`~arlkit.errors.ArlkitError` line saying what to add."""
    from concurrent.futures import ProcessPoolExecutor

    unguarded = unguarded_main_call()
    if unguarded is not None:
        from arlkit.errors import ArlkitError

        script, line = unguarded
        raise ArlkitError(f"workers={workers} starts worker processes, which import {os.path.basename(script)} "
                          f"again and would rerun its top-level code (line {line} starts the workers): put that "
                          'code under `if __name__ == "__main__":`, or use workers=1')

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_mp_context(), initializer=_worker_init,
                               initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        procs = list(getattr(pool, "_processes", {}).values())
        for p in procs:
            p.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.join(timeout=5)
        raise
    pool.shutdown(wait=True)


def map_jobs(fn: Callable, jobs: list, workers: int, progress: Callable[[int], None] | None = None) -> list:
    """``[fn(job) for job in jobs]``, in ``workers`` processes when ``workers > 1`` (``fn``
    must be importable); the results keep the jobs' order. ``progress(1)`` is called as each
    job finishes."""
    out: list = [None] * len(jobs)
    if workers == 1 or len(jobs) <= 1:
        for i, job in enumerate(jobs):
            out[i] = fn(job)
            if progress:
                progress(1)
        return out
    from concurrent.futures import as_completed

    with process_pool(min(workers, len(jobs))) as pool:
        futures = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
        for fut in as_completed(futures):
            out[futures[fut]] = fut.result()
            if progress:
                progress(1)
    return out
