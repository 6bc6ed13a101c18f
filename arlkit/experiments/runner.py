"""Running an experiment: a resumable JSONL store and local-process or Ray executors.

Each finished run is appended to ``runs.jsonl`` as one line, flushed and fsynced before
the next is written, so an interrupt or a crash loses no finished run. Rerunning skips
every key already in the file; a key recorded with different specs or seed is an error
(write to another ``--out``, or ``--fresh``). Results depend only on each run's cell, so
they are identical whichever executor and number of workers produced them.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Callable, Iterable

from arlkit.errors import ArlkitError, ConfigError
from arlkit.experiments.execute import execute_cell
from arlkit.experiments.spec import Cell

__all__ = ["ResultStore", "execute_cells", "EXECUTORS", "RunFailed"]

EXECUTORS = ("local", "ray")


class RunFailed(ArlkitError):
    """A run raised an exception; the runs finished before it are kept."""


class ResultStore:
    """An append-only JSONL file of run records, one per key, locked while open."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.records: dict[str, dict] = {}
        self.duplicates = 0
        self._fh = None

    def open(self) -> "ResultStore":
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(self.path, "a+b")
        try:
            import fcntl

            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            raise ArlkitError(f"{self.path} is being written by another process (another 'arlkit reproduce' "
                              f"with the same --out?)") from None
        except ImportError:  # no fcntl (Windows): no lock
            pass
        self._fh = fh
        self._load()
        return self

    def _load(self):
        fh = self._fh
        fh.seek(0)
        data = fh.read()
        good_end = 0
        pos = 0
        while pos < len(data):
            nl = data.find(b"\n", pos)
            if nl < 0:  # a line cut off by a crash mid-write: drop it
                break
            line = data[pos:nl]
            pos = nl + 1
            if line.strip():
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError:
                    lineno = data[:pos].count(b"\n")
                    raise ArlkitError(f"{self.path}: line {lineno} is not valid JSON; fix or remove it") from None
                key = rec.get("key")
                if not isinstance(key, str):
                    raise ArlkitError(f"{self.path}: a record has no 'key'")
                if key in self.records:
                    self.duplicates += 1
                else:
                    self.records[key] = rec
            good_end = pos
        if good_end < len(data):
            fh.truncate(good_end)
            fh.flush()
            os.fsync(fh.fileno())
        fh.seek(0, os.SEEK_END)

    def append(self, record: dict):
        key = record["key"]
        if key in self.records:  # never write a key twice
            return
        line = (json.dumps(record, sort_keys=True, allow_nan=False) + "\n").encode()
        self._fh.write(line)
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.records[key] = record

    def close(self):
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()


def check_compatible(store: ResultStore, cells: Iterable[Cell]):
    """Every finished record must match the cell that now has its key."""
    for c in cells:
        rec = store.records.get(c.key)
        if rec is None:
            continue
        for field, want in c.fingerprint().items():
            have = rec.get(field)
            if have != want:
                raise ConfigError(
                    f"{store.path}: run {c.key!r} was recorded with {field}={have!r} but the experiment now "
                    f"gives {field}={want!r}; write to another --out, or pass --fresh to start over")


# --- executors ------------------------------------------------------------------------------
def _worker_init():
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C


def _mp_context():
    import multiprocessing as mp

    methods = mp.get_all_start_methods()
    return mp.get_context("forkserver" if "forkserver" in methods else "spawn")


def execute_cells(cells: list[Cell], *, on_result: Callable[[dict], None], executor: str = "local",
                  workers: int = 1) -> None:
    """Run ``cells``, calling ``on_result(record)`` in this process as each finishes."""
    if executor not in EXECUTORS:
        raise ConfigError(f"--executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"--workers must be an integer >= 1, got {workers!r}")
    if not cells:
        return
    if executor == "ray":
        return _execute_ray(cells, on_result, workers)
    if workers == 1:
        for c in cells:
            try:
                rec = execute_cell(c.to_dict())
            except Exception as err:
                raise RunFailed(f"run {c.key!r} failed: {type(err).__name__}: {err}") from err
            on_result(rec)
        return
    _execute_pool(cells, on_result, workers)


def _execute_pool(cells, on_result, workers):
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    pool = ProcessPoolExecutor(max_workers=min(workers, len(cells)), mp_context=_mp_context(),
                               initializer=_worker_init)
    pending = {}
    queue = list(reversed(cells))
    clean = False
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
                    raise RunFailed(f"run {c.key!r} failed: {type(err).__name__}: {err}") from err
                on_result(rec)
        clean = True
    finally:
        if clean:
            pool.shutdown(wait=True)
        else:  # interrupted or failed: stop the workers now, keep what was recorded
            for f in pending:
                f.cancel()
            procs = list(getattr(pool, "_processes", {}).values())
            for p in procs:
                p.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            for p in procs:
                p.join(timeout=5)


def _execute_ray(cells, on_result, workers):
    try:
        import ray
    except ImportError:
        raise ConfigError("--executor ray needs Ray: pip install 'arlkit[ray]'") from None
    started_here = False
    if not ray.is_initialized():
        address = os.environ.get("RAY_ADDRESS")
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        started_here = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(execute_cell)
        capacity = max(1, int(ray.cluster_resources().get("CPU", workers)))
        pending = {}
        queue = list(reversed(cells))
        try:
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
                        cause = getattr(err, "cause", None) or err
                        raise RunFailed(f"run {c.key!r} failed: {type(cause).__name__}: {cause}") from err
                    on_result(rec)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
    finally:
        if started_here:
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


def timed(fn, *a, **k):
    t0 = time.perf_counter()
    out = fn(*a, **k)
    return out, time.perf_counter() - t0
