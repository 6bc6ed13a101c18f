"""Does a planner query Early Fork's chains and then take chain A? Over seeds, or from records.

    python benchmarks/early_fork_chain.py --agent bamcp++-paper:sims=200000 --seeds 20
    python benchmarks/early_fork_chain.py --records docs/results/table1-v2-paper/runs.jsonl

Issue 21's done-when: on ``early-fork:n=4,episodes=30`` (the paper's reading, known
transitions) ``bamcp++-paper`` at 200,000 simulations queries and takes chain A in at least 90 %
of 20 seeds. Running, a run "queries and takes chain A" when it queries at least once and every
episode of its second half is on chain A (it has committed); each run's line spells its
episodes' chains (``baab...AAAA``, lower case where the episode queried). Table 1's records
keep no actions, but with the paper's build (``chain_b=0``) chain A's last step is the only
pay, so a run's earned reward is its number of episodes on chain A; from records a run counts
when it queried and spent at least 80 % of its episodes on chain A (all but 6 of 30), a proxy
for having committed (a run that commits at the half-way point after exploring earns at least
50 %, one that stays on chain B much less).
"""

from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

#: From records: the share of a run's episodes on chain A for it to count as having taken chain A.
SHARE = 0.8


def took_chain_a(queries: int, episodes_on_a: float, episodes: int, chains: str | None = None) -> bool:
    """Queried, and committed to chain A: the second half of ``chains`` all A when the
    episodes' chains are known, else at least ``SHARE`` of the episodes on A."""
    if chains is not None:
        return queries >= 1 and set(chains[len(chains) // 2:].upper()) == {"A"}
    return queries >= 1 and episodes_on_a >= math.ceil(SHARE * episodes)


def from_runs(env: str, agent: str, seeds, episodes: int):
    """``(seed, queries, episodes on chain A, return, chains)`` of each run, from the fork's
    actions; ``chains`` spells the chain of every episode (``AAB...``), lower case where the
    episode queried."""
    from arlkit import make_agent_config, make_problem, run

    problem = make_problem(env, episodes=episodes)
    config = make_agent_config(agent)
    rows = []
    for seed in seeds:
        res = run(problem, config, seed=seed)
        at_fork = np.flatnonzero(res.states == problem.start_state)
        ends = list(at_fork[1:]) + [len(res.states)]
        chains = "".join(("A" if res.actions[t] == 0 else "B").lower() if res.queried[t:e].any() else
                         ("A" if res.actions[t] == 0 else "B") for t, e in zip(at_fork, ends))
        rows.append((seed, int(res.queries), chains.upper().count("A"), float(res.total_return), chains))
    return rows


def from_records(path: Path):
    """``{(group, agent): [(rep, queries, episodes on chain A, return)]}`` of the Early rows of a
    Table 1 results file made with ``rewards=paper`` and ``chain_b=0`` (earned = episodes on A)."""
    from arlkit.experiments.jsonl import read_records

    by = defaultdict(list)
    for r in read_records(path).records.values():
        env = r["config"]["env"]
        if env["name"] != "early-fork" or env.get("rewards") != "paper" or env.get("chain_b", 0.0) != 0.0:
            continue
        by[(r["group"], r["agent"], r["episodes"])].append((r["rep"], int(r["queries"]), r["earned"], r["return"]))
    return by


def _summary(rows, episodes: int) -> str:
    ok = sum(took_chain_a(r[1], r[2], episodes, r[4] if len(r) > 4 else None) for r in rows)
    mean = sum(r[3] for r in rows) / len(rows)
    queries = sum(r[1] for r in rows) / len(rows)
    return (f"queried and took chain A in {ok} of {len(rows)} runs ({100 * ok / len(rows):.0f} %); "
            f"return {mean:.2f}, queries {queries:.2f} a run")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="early-fork:n=4")
    ap.add_argument("--agent", default="bamcp++-paper:sims=200000")
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--records", type=Path, help="read a Table 1 runs.jsonl instead of running")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    if a.records:
        for (group, agent, episodes), rows in sorted(from_records(a.records).items()):
            print(f"{group} {agent}: {_summary(rows, episodes)}")
        return 0
    rows = from_runs(a.env, a.agent, range(a.seeds), a.episodes)
    for seed, q, on_a, ret, chains in rows:
        print(json.dumps({"seed": seed, "queries": q, "episodes_on_a": on_a, "return": ret, "chains": chains})
              if a.json else f"seed {seed:3d}  queries {q:3d}  episodes on chain A {on_a:3d}/{a.episodes}  "
                             f"return {ret:g}  {chains}")
    print(f"{a.env}, {a.episodes} episodes, {a.agent}, seeds 0-{a.seeds - 1}: {_summary(rows, a.episodes)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
