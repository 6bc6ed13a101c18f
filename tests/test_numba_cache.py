"""A damaged numba cache file is a cache miss (a warning), not a traceback."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

# CLI runs against a private cache that starts empty: everything compiles cold, then again
# after the damage (about half a minute each).
pytestmark = pytest.mark.slow

CMD = [sys.executable, "-m", "arlkit.cli", "run", "--env", "bandit", "--episodes", "4",
       "--agent", "bamcp++:sims=300", "--seed", "3", "--quiet", "--json"]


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
