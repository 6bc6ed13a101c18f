"""A damaged numba cache file is a cache miss (a warning), not a traceback."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

# Three CLI runs against an empty cache: everything compiles cold, twice (about a minute).
pytestmark = pytest.mark.slow

CMD = [sys.executable, "-m", "arlkit.cli", "run", "--env", "bandit", "--episodes", "4",
       "--agent", "bamcp++:sims=300", "--seed", "3", "--quiet", "--json"]


def _run(env):
    proc = subprocess.run(CMD, capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout), proc.stderr


def test_damaged_cache_files_are_recompiled_with_a_warning(tmp_path):
    env = {**os.environ, "ARLKIT_CACHE_DIR": str(tmp_path / "arlkit"), "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    first, _ = _run(env)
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
