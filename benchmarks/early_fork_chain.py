"""Does a planner query Early Fork's chains and then take chain A? Over seeds, or from records.

    python benchmarks/early_fork_chain.py --agent bamcp++-paper:sims=200000 --seeds 20
    python benchmarks/early_fork_chain.py --records docs/results/table1-v2-paper/runs.jsonl

Issue 21's done-when: on ``early-fork:n=4,episodes=30`` (the paper's reading, known
transitions) ``bamcp++-paper`` at 200,000 simulations queries and takes chain A in at least 90 %
of 20 seeds. A run "queries and takes chain A" when it queries at least once and takes chain A
at the fork in at least 90 % of its episodes (all but 3 of 30: room for exploring chain B).
With the paper's build (``chain_b=0``) chain A's last step is the only pay, so a run's earned
reward is the number of episodes it spent on chain A: the records alone answer it.
"""

from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from pathlib import Path

#: The share of a run's episodes on chain A for it to count as having taken chain A.
SHARE = 0.9


def took_chain_a(queries: int, episodes_on_a: float, episodes: int) -> bool:
    return queries >= 1 and episodes_on_a >= math.ceil(SHARE * episodes)


def from_runs(env: str, agent: str, seeds, episodes: int):
    """``(seed, queries, episodes on chain A, return)`` of each run, from the fork's actions."""
    from arlkit import make_agent_config, make_problem, run

    problem = make_problem(env, episodes=episodes)
    config = make_agent_config(agent)
    rows = []
    for seed in seeds:
        res = run(problem, config, seed=seed)
        at_fork = res.states == problem.start_state
        rows.append((seed, int(res.queries), int((res.actions[at_fork] == 0).sum()), float(res.total_return)))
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
    ok = sum(took_chain_a(q, a, episodes) for _, q, a, _ in rows)
    mean = sum(r for *_, r in rows) / len(rows)
    queries = sum(q for _, q, _, _ in rows) / len(rows)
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
    for seed, q, on_a, ret in rows:
        print(json.dumps({"seed": seed, "queries": q, "episodes_on_a": on_a, "return": ret}) if a.json else
              f"seed {seed:3d}  queries {q:3d}  episodes on chain A {on_a:3d}/{a.episodes}  return {ret:g}")
    print(f"{a.env}, {a.episodes} episodes, {a.agent}, seeds 0-{a.seeds - 1}: {_summary(rows, a.episodes)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
