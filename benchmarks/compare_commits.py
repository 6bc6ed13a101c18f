#!/usr/bin/env python3
"""Search speed of two commits, alternated in one run: the cost of a kernel change.

    python benchmarks/compare_commits.py BASE NEW [--rounds 5] [--sims 100000] [--repeats 5]
                                         [--cases bandit-T30,random-mdp-100]

Each commit is exported (``git archive``) into a temporary folder and imported from there
in its own process, so both use this environment's packages and neither the working tree.
The rounds alternate the two commits, and each process times ``--repeats`` whole searches per
case and agent of ``arlkit bench`` (after an untimed warm-up that compiles or loads the
cache), keeping the *fastest* CPU time of the searching thread: on a shared machine other
jobs only ever add time, so the minimum is the least disturbed measurement. Both commits
must simulate the same transitions (checked), so the ratio compares the same work. Prints,
per case, NEW's time over BASE's in every round and over the best of all rounds.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

#: Run in each process: import arlkit from the exported commit, not the editable install.
CHILD = r"""
import json, sys, time
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f)]
import arlkit
from arlkit import make_agent_config, make_problem
from arlkit.bench import AGENTS, CASES
sims, repeats, only = int(sys.argv[1]), int(sys.argv[2]), set(sys.argv[3].split(",")) - {""}
out = {}
for label, env, episodes, steps in CASES:
    if only and label not in only:
        continue
    task = make_problem(env, episodes=episodes, steps=steps).task()
    agents = {name: make_agent_config(spec.format(sims=sims)).build(task, 0) for name, spec in AGENTS.items()}
    for agent in agents.values():
        agent.action_info(0, task.start_state)
    best = {name: float("inf") for name in agents}
    for _ in range(repeats):
        for name, agent in agents.items():
            c0 = time.thread_time()
            _, info = agent.action_info(0, task.start_state)
            best[name] = min(best[name], time.thread_time() - c0)
            out[f"{label}/{name}"] = {"transitions": info["transitions"]}
    for name in agents:
        out[f"{label}/{name}"]["best_cpu_s"] = best[name]
print(json.dumps({"arlkit": arlkit.__file__, "cases": out}))
"""


def export(commit: str, into: Path) -> Path:
    """``commit``'s tree under ``into``, with the packages laid out as installed."""
    into.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(REPO), "archive", commit], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    site = into / "site"
    site.mkdir()
    for package, folder in (("arlkit", "arlkit"), ("arlkit_plugins", "plugins"), ("arlkit_viewer", "viewer")):
        (site / package).symlink_to(into / folder)
    return site


def measure(site: Path, sims: int, repeats: int, cases: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(site))
    p = subprocess.run([sys.executable, "-c", CHILD, str(sims), str(repeats), cases], capture_output=True, text=True,
                       env=env, cwd=site, timeout=3600)
    if p.returncode != 0:
        raise SystemExit(f"compare_commits: the run in {site} failed: {p.stderr.strip().splitlines()[-1:]}")
    out = json.loads(p.stdout.strip().splitlines()[-1])
    if not out["arlkit"].startswith(str(site)):
        raise SystemExit(f"compare_commits: imported {out['arlkit']}, not the exported commit")
    return out["cases"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--sims", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cases", default="", help="comma-separated case labels of arlkit bench (default: all)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="arlkit-compare-") as tmp:
        sites = {"base": export(args.base, Path(tmp) / "base"), "new": export(args.new, Path(tmp) / "new")}
        rounds = []
        for r in range(args.rounds):
            order = ("base", "new") if r % 2 == 0 else ("new", "base")
            got = {which: measure(sites[which], args.sims, args.repeats, args.cases) for which in order}
            for case in got["base"]:
                if got["base"][case]["transitions"] != got["new"][case]["transitions"]:
                    raise SystemExit(f"compare_commits: {case}: the commits simulate different transitions")
            rounds.append(got)
            print(f"round {r + 1} done, load {os.getloadavg()[0]:.1f}", file=sys.stderr, flush=True)
    print(f"{'case':30s} {'new/base CPU time, per round':>40s}   best of all rounds (ms)")
    for case in rounds[0]["base"]:
        per = [g["new"][case]["best_cpu_s"] / g["base"][case]["best_cpu_s"] for g in rounds]
        base = min(g["base"][case]["best_cpu_s"] for g in rounds)
        new = min(g["new"][case]["best_cpu_s"] for g in rounds)
        print(f"{case:30s} {' '.join(f'{x:.3f}' for x in per):>40s}   {base * 1e3:.0f} -> {new * 1e3:.0f} "
              f"({new / base:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
