"""A damaged numba cache file is a cache miss (a warning), not a traceback."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

# CLI runs against a private cache that starts empty: everything compiles cold, then again
# after the damage (about half a minute each).
pytestmark = pytest.mark.slow

CMD = [sys.executable, "-m", "arlkit.cli", "run", "--env", "bandit", "--episodes", "4",
       "--agent", "bamcp:sims=300,rollout=random", "--seed", "3", "--quiet", "--json"]  # a small kernel: a cold compile of 4-5 s


def _run(env):
    proc = subprocess.run(CMD, capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout), proc.stderr


@pytest.fixture(scope="module")
def private_cache(tmp_path_factory):
    """A private kernel and numba cache, filled by one cold run: ``(folder, env, first run's
    result)``. Both tests damage it and leave it working (each ends with a clean run), so the
    second does not pay for a cold compile of its own."""
    folder = tmp_path_factory.mktemp("private-cache")
    env = {**os.environ, "ARLKIT_CACHE_DIR": str(folder / "arlkit"), "NUMBA_CACHE_DIR": str(folder / "numba")}
    first, _ = _run(env)
    return folder, env, first


def test_damaged_cache_files_are_recompiled_with_a_warning(private_cache):
    tmp_path, env, first = private_cache
    files = sorted(p for p in tmp_path.rglob("*") if p.suffix in (".nbi", ".nbc"))
    assert any(p.suffix == ".nbi" for p in files) and any(p.suffix == ".nbc" for p in files)
    for k, path in enumerate(files):  # garbage, truncation and emptiness
        data = path.read_bytes()
        path.write_bytes(b"\x80garbage" if k % 3 == 0 else data[: len(data) // 2] if k % 3 == 1 else b"")
    again, err = _run(env)
    assert again["return"] == first["return"] and again["queries"] == first["queries"]
    assert "could not be read" in err and "compiling afresh" in err and "Traceback" not in err
    _, err = _run(env)  # the files were rewritten: a clean cache again
    assert "could not be read" not in err


def test_planted_or_damaged_kernel_bytecode_is_never_run(private_cache):
    """Python's bytecode cache checks a .pyc against its source's mtime and size only, and the
    generated kernel's are fixed: a .pyc of edited source beside it must not run (issue 26,
    item 4), and one with garbage after a valid header must cost no warning."""
    import importlib.util
    import marshal

    tmp_path, env, first = private_cache
    (source,) = (tmp_path / "arlkit" / "kernels").glob("arlkit_kernel_*.py")
    st = source.stat()
    planted = tmp_path / "planted"
    evil = compile(f"open({str(planted)!r}, 'w').close()\n" + source.read_text(), str(source), "exec")
    header = importlib.util.MAGIC_NUMBER + (0).to_bytes(4, "little") + int(st.st_mtime).to_bytes(4, "little") \
        + (st.st_size & 0xFFFFFFFF).to_bytes(4, "little")  # what the import system checks: a timestamp pyc
    pyc = source.parent / "__pycache__" / f"{source.stem}.{sys.implementation.cache_tag}.pyc"
    pyc.parent.mkdir(exist_ok=True)
    pyc.write_bytes(header + marshal.dumps(evil))
    again, err = _run(env)
    assert not planted.exists(), "the planted bytecode ran"
    assert again["return"] == first["return"] and again["queries"] == first["queries"]
    assert not pyc.exists(), "the stale bytecode was left in place"
    pyc.write_bytes(header + b"\x00garbage")
    _, err = _run(env)
    assert "failed to import" not in err and "warn" not in err.lower(), err


#: Builds a planner, says it is ready, waits for the go file, searches once, and prints how
#: many times it compiled the composed search kernel (numba's compile events).
CONCURRENT_SCRIPT = """
import sys, time
from pathlib import Path
from numba.core import event
from arlkit import make_agent_config, make_problem

compiled = []


class Listener(event.Listener):
    def on_start(self, ev):
        fn = getattr((ev.data or {}).get("dispatcher"), "py_func", None)
        if getattr(fn, "__module__", "").startswith("arlkit_kernel_"):
            compiled.append(fn.__module__)

    def on_end(self, ev):
        pass


event.register("numba:compile", Listener())
task = make_problem("bandit", episodes=2).task()
agent = make_agent_config("bamcp:sims=50,rollout=random").build(task, 0)
Path(sys.argv[1]).touch()
while not Path(sys.argv[2]).exists():
    time.sleep(0.005)
agent.action_info(0, 0)
print(len(compiled))
"""


def test_processes_starting_on_a_cold_cache_compile_a_kernel_once(tmp_path):
    """Two processes that call the same search kernel for the first time at the same moment:
    one compiles it and the other loads it from the cache (arlkit.search.composed.compile_lock),
    instead of both spending the compile's seconds. A private kernel folder makes the kernel
    cold; numba's cache of the parts is the run's own."""
    (tmp_path / "search.py").write_text(CONCURRENT_SCRIPT)
    env = {**os.environ, "ARLKIT_CACHE_DIR": str(tmp_path / "arlkit")}
    go = tmp_path / "go"
    procs = [subprocess.Popen([sys.executable, "search.py", str(tmp_path / f"ready{k}"), str(go)], cwd=tmp_path,
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for k in range(2)]
    try:
        deadline = time.monotonic() + 300
        while not all((tmp_path / f"ready{k}").exists() for k in range(2)):
            assert time.monotonic() < deadline and all(p.poll() is None for p in procs), \
                [p.communicate()[1][-2000:] for p in procs if p.poll() is not None]
            time.sleep(0.01)
        go.touch()
        outs = [p.communicate(timeout=600) for p in procs]
    finally:
        for p in procs:
            p.kill()
    assert all(p.returncode == 0 for p in procs), [err[-2000:] for _, err in outs]
    assert sorted(int(out) for out, _ in outs) == [0, 1]
