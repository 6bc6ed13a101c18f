"""Every script in examples/ runs to the end at the tiny budget (ARLKIT_EXAMPLE_BUDGET=tiny),
so the examples cannot go stale; each is a jupytext percent-format script (it opens as a
notebook)."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCRIPTS = sorted(p for p in EXAMPLES.glob("[0-9]*.py"))
NEEDS = {"04_gymnasium.py": "gymnasium"}


def test_there_are_examples():
    assert len(SCRIPTS) >= 5, SCRIPTS


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_example_is_a_percent_format_notebook(script):
    text = script.read_text()
    assert text.startswith("# ---\n# jupyter:\n#   jupytext:\n#     formats: py:percent\n")
    assert text.count("\n# %%") >= 3 and "\n# %% [markdown]\n# # " in text  # a title cell, then code cells


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_example_opens_as_a_notebook(script):
    jupytext = pytest.importorskip("jupytext")
    nb = jupytext.read(script)
    kinds = [cell.cell_type for cell in nb.cells]
    assert kinds[0] == "markdown" and nb.cells[0].source.startswith("# ") and kinds.count("code") >= 3, kinds
    assert nb.metadata["jupytext"]["formats"] == "py:percent"
    # and back to the same script: nothing is lost in the round trip (but the version stamp)
    def text(t):
        return [line for line in t.strip().splitlines() if "jupytext_version:" not in line]

    assert text(jupytext.writes(nb, fmt="py:percent")) == text(script.read_text())


#: Examples whose run compiles a part defined in the script itself (not cacheable: compiled
#: afresh in every process, about 30 s): slow, so the quick command stays quick; CI runs them.
_COMPILES_ITS_OWN_PART = {"02_selection_part.py"}


@pytest.mark.parametrize("script", [pytest.param(p, marks=pytest.mark.slow) if p.name in _COMPILES_ITS_OWN_PART
                                    else p for p in SCRIPTS], ids=[p.name for p in SCRIPTS])
def test_example_runs_at_the_tiny_budget(script, tmp_path):
    need = NEEDS.get(script.name)
    if need and importlib.util.find_spec(need) is None:
        pytest.skip(f"{script.name} needs {need}")
    # (not TMPDIR: Ray's socket paths under a pytest folder exceed the 107 bytes AF_UNIX allows)
    env = dict(os.environ, ARLKIT_EXAMPLE_BUDGET="tiny", ARLKIT_EXAMPLE_OUT=str(tmp_path / "out"), MPLBACKEND="Agg")
    env.pop("ARLKIT_PLUGINS", None)
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=900, env=env,
                       cwd=tmp_path)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-4000:]
    assert p.stdout.strip() and "Traceback" not in p.stderr, p.stderr[-4000:]
