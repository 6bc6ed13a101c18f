"""Model-free agents on Table 1's rows, many runs each: how docs/modelfree.md chose the defaults.

    python benchmarks/modelfree_rows.py random first-n mcch:mu=20 --fork-runs 20 --mdp-runs 8

Rows: ``Train`` (the tuning MDPs, random-mdp seeds 1000..1024, never used by Table 1),
``Rand-25`` (seeds 0..24) and the eight Fork rows as Table 1 runs them (unknown transitions,
Dirichlet(0.2) prior, c = 0.5). Prints one line per agent: mean[SD] of the return and the mean
number of queries (``q``) on each row. Model-free runs take milliseconds: the whole default
set of rows is a few seconds per agent on 2 workers.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

FORK = "{kind}-fork:n={n},transitions=unknown,transition_alpha=0.2"
ROWS = {"Train": ("random", range(1000, 1025)), "Rand-25": ("random", range(25))}
for _kind, _name in (("late", "Late"), ("early", "Early")):
    for _n, _episodes in ((4, 30), (5, 30), (4, 50), (5, 50)):
        ROWS[f"{_name}{_n}-{_episodes}"] = (FORK.format(kind=_kind, n=_n), _episodes)


def _one(job):
    agent, row, seed = job
    from arlkit import make_agent_config, make_problem, run

    env, arg = ROWS[row]
    cfg = make_agent_config(agent)
    if env == "random":
        out = []
        for mdp in arg:
            res = run(make_problem(f"random-mdp:seed={mdp}"), cfg, seed=seed)
            out.append((res.total_return, res.queries))
        return out
    res = run(make_problem(env, episodes=arg), cfg, seed=seed)
    return [(res.total_return, res.queries)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("agents", nargs="+", help="agent specs")
    ap.add_argument("--fork-runs", type=int, default=20, help="runs (seeds) per Fork row")
    ap.add_argument("--mdp-runs", type=int, default=8, help="runs (seeds) per random MDP")
    ap.add_argument("--rows", default=",".join(ROWS), help="comma-separated rows")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    rows = a.rows.split(",")
    unknown = [r for r in rows if r not in ROWS]
    if unknown:
        ap.error(f"unknown rows {unknown}; known: {', '.join(ROWS)}")
    print("| agent | " + " | ".join(rows) + " |")
    print("|---" * (len(rows) + 1) + "|")
    with ProcessPoolExecutor(a.workers) as ex:
        for agent in a.agents:
            cells = []
            for row in rows:
                n = a.mdp_runs if ROWS[row][0] == "random" else a.fork_runs
                res = [x for out in ex.map(_one, [(agent, row, s) for s in range(n)]) for x in out]
                ret = np.array([x[0] for x in res])
                queries = np.array([x[1] for x in res])
                sd = ret.std(ddof=1) if ret.size > 1 else 0.0
                cells.append(f"{ret.mean():.1f}[{sd:.1f}] q{queries.mean():.0f}")
            print(f"| `{agent}` | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
