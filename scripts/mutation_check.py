#!/usr/bin/env python3
"""A small mutation check of the search kernel and the exact solver: does a test fail when
the code is wrong?

    python scripts/mutation_check.py                       # every mutation, its relevant tests
    python scripts/mutation_check.py --only countdown,reward-hits
    python scripts/mutation_check.py --without tests/test_search_reference.py   # "before"
    python scripts/mutation_check.py --list

Each mutation replaces one line's text in ``arlkit/search`` or ``arlkit/exact`` (the text
must occur exactly once, else the mutation is reported as stale). For each, the repository
(without ``.git`` and ``.venv``) is copied to a temporary folder, the mutation applied
there, and the mutation's relevant tests are run from the copy (``python -m pytest -x -q -n 0
-m "not slow"``, the copy first on ``PYTHONPATH`` and as the working folder, so the tests
and the CLI subprocesses they start import the mutated ``arlkit``). A mutation whose tests
all pass *survived*: no test noticed. The repository itself is never modified.

Numba's cached machine code of the packages that were not mutated is copied along (its
index is keyed on each file's modification time and size, which the copy keeps), so only
the mutated package and the composed search kernels compile afresh; the composed kernels go
to a cache folder of this run (``ARLKIT_CACHE_DIR``). Exit status: 0 when no mutation
survived, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import attrs

ROOT = Path(__file__).resolve().parents[1]
SEARCH_TESTS = ("tests/test_search_reference.py", "tests/test_search.py")  # the exact references first: -x stops sooner
EXACT_TESTS = ("tests/test_exact.py",)


@attrs.frozen
class Mutation:
    name: str
    path: str  # relative to the repository
    old: str
    new: str
    tests: tuple[str, ...]
    why: str


MUTATIONS = (
    Mutation("countdown", "arlkit/search/kernel.py", "root_left = L - settings.root_t % L",
             "root_left = L - (settings.root_t + 1) % L", SEARCH_TESTS,
             "the episode-end countdown starts one step off (issue 23)"),
    Mutation("reward-hits", "arlkit/search/belief_model.py", "model.reward_hits[s, a] += 1.0",
             "model.reward_hits[s, a] += 0.0", SEARCH_TESTS,
             "an observed success is not counted in the simulation's predictive (issue 23)"),
    Mutation("tree-reset", "arlkit/search/kernel.py", "left = L if ep_end else left - 1",
             "left = left - 1", SEARCH_TESTS, "the countdown is not restarted after an episode ends in the tree"),
    Mutation("rollout-reset", "arlkit/search/kernel.py", "rleft = L if ep_end else rleft - 1",
             "rleft = rleft - 1", SEARCH_TESTS, "the countdown is not restarted after an episode ends in a rollout"),
    Mutation("query-cost", "arlkit/search/kernel.py", "net = r - settings.cost", "net = r", SEARCH_TESTS,
             "a query costs nothing in the tree"),
    Mutation("rollout-discount", "arlkit/search/kernel.py", "disc *= discount", "disc *= 1.0", SEARCH_TESTS,
             "rollouts ignore the discount"),
    Mutation("unobserved-mean", "arlkit/search/belief_model.py", "reward = p * rw.scale[s, a]",
             "reward = rw.mean_reward[s, a]", SEARCH_TESTS,
             "an unqueried step ignores the rewards this simulation already observed"),
    Mutation("transition-urn", "arlkit/search/belief_model.py", "model.next_counts[s, a, nxt] += 1.0",
             "model.next_counts[s, a, nxt] += 0.0", SEARCH_TESTS,
             "a drawn next state is not counted in the simulation's Dirichlet predictive"),
    Mutation("exact-episode-end", "arlkit/exact/kernels/counts.py",
             "return (t + 1) % m.episode_length == 0 or t + 1 == m.horizon",
             "return (t + 2) % m.episode_length == 0 or t + 1 == m.horizon", EXACT_TESTS,
             "the exact solver resets one step early"),
    Mutation("exact-query-cost", "arlkit/exact/kernels/values.py",
             "q[1, a] = (r - m.cost + gamma * cont_seen)",
             "q[1, a] = (r + gamma * cont_seen)", EXACT_TESTS, "the exact solver's informative query is free"),
    Mutation("exact-predictive", "arlkit/exact/kernels/values.py",
             "p[lv] = (m.prior[j, lv] + c[K * j + lv]) / total",
             "p[lv] = (m.prior[j, lv] + c[K * j + lv]) / (total + 1.0)", EXACT_TESTS,
             "the exact solver's predictive is off by one count"),
    Mutation("exact-count", "arlkit/exact/kernels/counts.py", "work[inc] += 1", "work[inc] += 0", EXACT_TESTS,
             "an observation is not added to the belief's counts"),
)


def _ignore(folder, names):
    skip = {".git", ".venv", ".pytest_cache", ".hypothesis", "__pycache__"}
    return [n for n in names if n in skip or n.endswith(".egg-info")]


def _copy_numba_caches(dst: Path, mutated_package: Path):
    """Numba's cache files of every package but the mutated one (a function there may have
    inlined the mutated code, and numba does not track that across files)."""
    for cache in ROOT.glob("arlkit/**/__pycache__"):
        package = cache.parent.relative_to(ROOT)
        if package == mutated_package:
            continue
        files = [p for p in cache.iterdir() if p.suffix in (".nbi", ".nbc")]
        if files:
            (dst / package / "__pycache__").mkdir(parents=True, exist_ok=True)
            for p in files:
                shutil.copy2(p, dst / package / "__pycache__" / p.name)


def run_one(m: Mutation, without: set[str], kernel_cache: Path, markers: str, timeout: float) -> dict:
    source = (ROOT / m.path).read_text()
    count = source.count(m.old)
    tests = [t for t in m.tests if t not in without]
    if count != 1:
        return {"name": m.name, "result": "stale", "detail": f"its text occurs {count} times in {m.path}"}
    if not tests:
        return {"name": m.name, "result": "no tests", "detail": ""}
    with tempfile.TemporaryDirectory(prefix=f"arlkit-mutant-{m.name}-") as tmp:
        copy = Path(tmp) / "repo"
        shutil.copytree(ROOT, copy, ignore=_ignore, symlinks=True)
        _copy_numba_caches(copy, Path(m.path).parent)
        (copy / m.path).write_text(source.replace(m.old, m.new))
        env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTEST_ADDOPTS")}
        env.update(PYTHONPATH=str(copy) + os.pathsep + env.get("PYTHONPATH", ""), ARLKIT_CACHE_DIR=str(kernel_cache),
                   PYTHONDONTWRITEBYTECODE="1")
        where = subprocess.run([sys.executable, "-c", "import arlkit; print(arlkit.__file__)"], cwd=copy, env=env,
                               capture_output=True, text=True)
        if not where.stdout.strip().startswith(str(copy)):
            raise SystemExit(f"mutation_check: the copy's arlkit is not the one imported ({where.stdout.strip()} "
                             f"{where.stderr.strip()[-300:]}); is arlkit installed in another way?")
        cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-n", "0", "-p", "no:cacheprovider", "-p", "no:randomly",
               "-m", markers, *tests]
        started = time.perf_counter()
        try:
            proc = subprocess.run(cmd, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return {"name": m.name, "result": "killed", "detail": f"timed out after {timeout:.0f} s",
                    "seconds": time.perf_counter() - started}
        seconds = time.perf_counter() - started
        out = proc.stdout.splitlines()
        failed = [line.split(" ", 1)[1].split(" - ")[0] for line in out if line.startswith(("FAILED ", "ERROR "))]
        if proc.returncode == 0:
            return {"name": m.name, "result": "survived", "detail": out[-1] if out else "", "seconds": seconds}
        if proc.returncode == 1 and failed:
            return {"name": m.name, "result": "killed", "detail": failed[0], "seconds": seconds}
        tail = " | ".join((proc.stdout + proc.stderr).strip().splitlines()[-3:])
        return {"name": m.name, "result": "killed", "detail": f"pytest exit {proc.returncode}: {tail}",
                "seconds": seconds}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", help="comma-separated mutation names (default: all)")
    ap.add_argument("--without", action="append", default=[], metavar="TEST_FILE",
                    help="leave this test file out of every mutation's tests (repeatable): the 'before' count")
    ap.add_argument("--slow", action="store_true", help="also run the tests marked slow")
    ap.add_argument("--timeout", type=float, default=1200.0, help="seconds per mutation (default 1200)")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    args = ap.parse_args(argv)
    chosen = list(MUTATIONS)
    if args.only:
        names = args.only.split(",")
        unknown = sorted(set(names) - {m.name for m in MUTATIONS})
        if unknown:
            ap.error(f"--only: unknown mutation {', '.join(unknown)}; choose from {', '.join(m.name for m in MUTATIONS)}")
        chosen = [m for m in MUTATIONS if m.name in names]
    if args.list:
        for m in chosen:
            print(f"{m.name:18} {m.path}: {m.why}\n{'':18}   {m.old!r} -> {m.new!r}")
        return 0
    without = {w.removeprefix("./") for w in args.without}
    survived = 0
    with tempfile.TemporaryDirectory(prefix="arlkit-mutants-kernels-") as kernels:
        for m in chosen:
            r = run_one(m, without, Path(kernels), "" if args.slow else "not slow", args.timeout)
            survived += r["result"] == "survived"
            secs = f"{r['seconds']:6.0f} s" if "seconds" in r else "        "
            print(f"{r['result']:9} {m.name:18} {secs}  {r['detail']}", flush=True)
    print(f"{survived} of {len(chosen)} mutations survived")
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
