"""Root-parallel search at equal total simulations: threads=N against threads=1, against the exact solver.

    python benchmarks/threads_quality.py --agent bamcp++ --sims 10000 --threads 1,2,4 --draws 100 \
        --row bandit:15 --row bandit:30 --row late-fork:n=4:30

Each row is ``arlkit evaluate`` (:func:`arlkit.evaluation.evaluate`) of ``AGENT:sims=S,threads=N``
for every N, on the same ``draws`` problems from the prior (seed 0) with the same run seeds,
so that besides each agent's gap to the Bayes-optimal policy (paired with the exact policy on
each draw) the difference threads=N minus threads=1 is paired too, draw by draw. A row is
``ENV:EPISODES`` (the last ``:``-field is the episode count). Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from arlkit.evaluation import evaluate


def _row(text: str) -> tuple[str, int]:
    env, _, episodes = text.rpartition(":")
    if not env or not episodes.isdigit() or int(episodes) < 1:
        raise argparse.ArgumentTypeError(f"a row is ENV:EPISODES (e.g. bandit:30), got {text!r}")
    return env, int(episodes)


def _counts(text: str) -> list[int]:
    try:
        counts = [int(x) for x in text.split(",")]
    except ValueError:
        counts = []
    if not counts or min(counts) < 1 or counts[0] != 1:
        raise argparse.ArgumentTypeError(f"--threads must be a comma list of integers >= 1 starting with 1, got {text!r}")
    return counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agent", default="bamcp++")
    ap.add_argument("--sims", type=int, default=10_000)
    ap.add_argument("--threads", type=_counts, default=[1, 2, 4])
    ap.add_argument("--draws", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--row", type=_row, action="append", required=True)
    a = ap.parse_args(argv)
    print(f"*{a.agent} at {a.sims:,} simulations a step in total, {a.draws} draws from the prior, seed {a.seed}; "
          f"diff: agent minus the Bayes-optimal policy on the same draws [paired SE]; vs threads=1: the paired "
          f"difference of returns on the same draws [SE]*\n")
    print("| task | threads | return | Bayes, same draws | diff [SE] | ratio | queries (agent / Bayes) "
          "| vs threads=1 [SE] | wall |")
    print("|---|---|---|---|---|---|---|---|---|")
    for env, episodes in a.row:
        base = None
        for n in a.threads:
            started = time.perf_counter()
            res = evaluate(env, f"{a.agent}:sims={a.sims},threads={n}", episodes=episodes, draws=a.draws, seed=a.seed)
            wall = time.perf_counter() - started
            if base is None:
                base, versus = res.returns, "-"
            else:
                d = res.returns - base
                versus = f"{d.mean():+.2f} [{d.std(ddof=1) / math.sqrt(len(d)):.2f}]"
            label = f"{env}, {'T' if env.startswith('bandit') else 'episodes'} = {episodes}"
            print(f"| {label} | {n} | {res.mean_return:.2f} | {res.mean_bayes:.2f} | {res.diff:+.2f} [{res.se:.2f}] "
                  f"| {res.ratio:.3f} | {np.mean(res.queries):.2f} / {np.mean(res.bayes_queries):.2f} | {versus} "
                  f"| {wall:.0f} s |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
