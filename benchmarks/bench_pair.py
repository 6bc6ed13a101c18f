"""Planner speed of this checkout against another one (before/after a change), paired in time.

    git archive <commit> | tar -x -C /tmp/arlkit-base
    python benchmarks/bench_pair.py --base /tmp/arlkit-base --rounds 8

Each round runs, for every ``arlkit bench`` case, one fresh process with the other code and
one with this code (the order alternating between rounds); each process times ``--repeats``
whole 20,000-simulation searches of BAMCP and BAMCP++ at the first real step, alternating
the two, by the CPU time of the searching thread (steadier than wall time on a machine that
other jobs share). It prints, per case, the median and range over the rounds of the speed
ratio this/other (simulated transitions per CPU second) and of BAMCP++'s cost per simulated
transition over BAMCP's, for both codes.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from arlkit.bench import CASES

_CODE = """
import json, sys, time
from arlkit import make_agent_config, make_problem
env, episodes, steps, agents, repeats = json.loads(sys.argv[1])
task = make_problem(env, episodes=episodes, steps=steps).task()
built = {n: make_agent_config(s).build(task, 0) for n, s in agents.items()}
for a in built.values():
    a.action_info(0, task.start_state)
out = {n: [0.0, 0] for n in agents}
for _ in range(repeats):
    for n, a in built.items():
        t0 = time.thread_time()
        _, info = a.action_info(0, task.start_state)
        out[n][0] += time.thread_time() - t0
        out[n][1] += info["transitions"]
print(json.dumps({n: v[1] / v[0] for n, v in out.items()}))
"""

AGENTS = {"bamcp": "bamcp:sims=20000", "bamcp++": "bamcp++:sims=20000"}


def _site_for(source: Path, into: Path) -> Path:
    """A folder that makes a source tree importable the way an installed arlkit is (the
    built-in plugins are imported as ``arlkit_plugins``, the viewer as ``arlkit_viewer``)."""
    for name, sub in (("arlkit", "arlkit"), ("arlkit_plugins", "plugins"), ("arlkit_viewer", "viewer")):
        if (source / sub).exists():
            (into / name).symlink_to(source / sub)
    return into


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", type=Path, required=True, help="source tree of the code to compare against")
    p.add_argument("--rounds", type=int, default=8)
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--cases", default=",".join(c[0] for c in CASES), help="comma list of bench case labels")
    args = p.parse_args(argv)
    wanted = args.cases.split(",")
    cases = [c for c in CASES if c[0] in wanted]
    with tempfile.TemporaryDirectory() as tmp:
        # The processes run in an empty folder (python -c puts the working folder first on
        # sys.path), with the other code's site on PYTHONPATH only for the other's processes.
        (Path(tmp) / "site").mkdir()
        (Path(tmp) / "run").mkdir()
        site = _site_for(args.base.resolve(), Path(tmp) / "site")
        codes = {"other": {"PYTHONPATH": str(site), "ARLKIT_CACHE_DIR": str(Path(tmp) / "kcache")}, "this": {}}
        ratios: dict = {}
        for r in range(args.rounds):
            for label, env, episodes, steps in cases:
                got = {}
                for code in (["other", "this"] if r % 2 == 0 else ["this", "other"]):
                    env_vars = dict(os.environ, **codes[code])
                    proc = subprocess.run([sys.executable, "-c", _CODE, json.dumps([env, episodes, steps, AGENTS,
                                                                                   args.repeats])],
                                          capture_output=True, text=True, env=env_vars, cwd=Path(tmp) / "run")
                    if proc.returncode:
                        print(proc.stderr[-2000:], file=sys.stderr)
                        return 1
                    got[code] = json.loads(proc.stdout.strip().splitlines()[-1])
                    if r == 0 and label == cases[0][0]:
                        where = subprocess.run([sys.executable, "-c", "import arlkit; print(arlkit.__file__)"],
                                               capture_output=True, text=True, env=env_vars, cwd=Path(tmp) / "run")
                        print(f"{code}: {where.stdout.strip()}", file=sys.stderr)
                for agent in AGENTS:
                    ratios.setdefault((label, f"{agent} this/other speed"), []).append(
                        got["this"][agent] / got["other"][agent])
                for code in ("other", "this"):
                    ratios.setdefault((label, f"{code}: BAMCP++ cost / BAMCP's"), []).append(
                        got[code]["bamcp"] / got[code]["bamcp++"])
                    ratios.setdefault((label, f"{code}: M transitions per CPU s (BAMCP, BAMCP++)"), []).append(
                        (round(got[code]["bamcp"] / 1e6, 1), round(got[code]["bamcp++"] / 1e6, 1)))
            print(f"round {r + 1}/{args.rounds} done, load average {os.getloadavg()[0]:.1f}", file=sys.stderr)
    for (label, what), values in ratios.items():
        if isinstance(values[0], tuple):
            print(f"{label:22s} {what}: {values}")
        else:
            v = sorted(values)
            print(f"{label:22s} {what}: median {statistics.median(v):.3f} [{v[0]:.3f}, {v[-1]:.3f}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
