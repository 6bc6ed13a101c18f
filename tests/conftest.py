"""How the suite runs: the quick command and the full one (issue 23).

``python -m pytest -q`` (the README's command) leaves out the tests marked ``slow``: the
statistical ones that need many seeds, and those that start many processes or compile
kernels cold on purpose (fault injection, damaged caches, the JIT against pure Python).
``python -m pytest -q --slow`` runs every test; ``.ci/run`` does, so CI loses no coverage.
Naming a test by its node id (``file.py::test``) or selecting with ``-m`` runs it as well.

Tests run in parallel across the cores (pytest-xdist, ``-n auto`` in pyproject.toml) and a
whole file goes to one worker (``--dist loadgroup``, one group per file unless a test names
its own ``xdist_group``): the tests of a file mostly compose the same search kernels, so one
worker compiles them and the other does not compile them again at the same moment. The
files that take longest are handed out first (``_LONGEST_FIRST``). Every
process of the run (workers and the CLI subprocesses the tests start) shares numba's and
arlkit's on-disk kernel caches, so each part combination compiles once per clean checkout.
"""

from __future__ import annotations

from pathlib import Path

import pytest

_LEFT_OUT = pytest.StashKey[int]()


def pytest_addoption(parser):
    parser.addoption("--slow", action="store_true", default=False,
                     help="also run the tests marked slow (statistical, subprocess-heavy, cold compiles), as CI does")


def _named_explicitly(config, item) -> bool:
    """Whether the command line names this test (``path::name``, a parameter set or a class)."""
    for arg in config.args:
        path, sep, rest = arg.partition("::")
        if sep and Path(config.invocation_params.dir, path).resolve() == item.path \
                and item.nodeid.partition("::")[2].startswith(rest):
            return True
    return False


#: Files whose tests must share a worker, in file order: test_cli.py's fig4 smoke run compiles
#: the kernels that the smoke runs of test_experiments.py then hold to a 60 s bound.
_SHARED_GROUPS = {"test_cli": "smoke-experiments", "test_experiments": "smoke-experiments"}


#: The groups that take longest (wall seconds of `.ci/run`'s tests, measured 2026-12-22), in
#: that order: they are handed out first, so that the last group to start is a short one and
#: neither worker waits long for the other at the end (longest-first scheduling). Only the
#: order depends on this list; a stale one costs some idle time, never a test.
_LONGEST_FIRST = ("test_docs", "smoke-experiments", "test_search", "test_plugin_contract", "test_experiments_faults",
                  "test_fuzz_inputs", "test_numba_cache", "test_belief_parts", "test_fault_interrupt", "test_examples",
                  "test_web_viewer", "test_parts", "test_plugins", "test_search_categorical", "test_exact",
                  "test_experiments_fuzz", "test_profile_transition", "test_threads")


def _group(item) -> str:
    return item.get_closest_marker("xdist_group").args[0]


@pytest.hookimpl(tryfirst=True)  # before xdist reads the groups
def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            stem = item.path.stem
            item.add_marker(pytest.mark.xdist_group(_SHARED_GROUPS.get(stem, stem)))
    rank = {g: k for k, g in enumerate(_LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(_group(item), len(rank)))  # stable: a group keeps its order
    if config.getoption("--slow") or config.option.markexpr:
        return
    keep, slow = [], []
    for item in items:
        (slow if item.get_closest_marker("slow") and not _named_explicitly(config, item) else keep).append(item)
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = keep
        config.stash[_LEFT_OUT] = len(slow)


def pytest_sessionfinish(session):
    workeroutput = getattr(session.config, "workeroutput", None)  # an xdist worker: tell the controller
    if workeroutput is not None:
        workeroutput["slow_left_out"] = session.config.stash.get(_LEFT_OUT, 0)


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    count = getattr(node, "workeroutput", {}).get("slow_left_out", 0)
    node.config.stash[_LEFT_OUT] = max(node.config.stash.get(_LEFT_OUT, 0), count)


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    left_out = config.stash.get(_LEFT_OUT, 0)
    if left_out:
        terminalreporter.write_line(f"{left_out} tests marked slow were left out: python -m pytest -q --slow "
                                    "runs them too (as .ci/run does)")
