"""Which fork action a planner queries at the first step of Early Fork, over many seeds.

    python benchmarks/first_query.py --sims 200000 --seeds 40

Under the generating prior the two fork actions are exchangeable, so a planner without a bias
should query (or take) each about equally often. Table 1's account of the untuned `bamcp++`
on Early Fork (README) rests on this: the run follows whichever fork action its first query
hit, so the chain it ends on is this coin. Prints one line: the counts of (query?, action).
"""

from __future__ import annotations

import argparse
import collections

from arlkit import make_agent_config, make_problem


def first_decisions(env: str, agent: str, seeds, episodes: int = 50, cost: float = 0.5) -> collections.Counter:
    """Counter of ``(queried, action)`` at step 0 over ``seeds``."""
    problem = make_problem(env, episodes=episodes, cost=cost)
    task = problem.task()
    config = make_agent_config(agent)
    counts = collections.Counter()
    for seed in seeds:
        query, action = config.build(task, seed).act(0, task.start_state)
        counts[(bool(query), int(action))] += 1
    return counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="early-fork:n=5,transitions=unknown,transition_alpha=0.2,rewards=scaled")
    ap.add_argument("--agent", default="bamcp++")
    ap.add_argument("--sims", type=int, default=200_000)
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--episodes", type=int, default=50)
    a = ap.parse_args(argv)
    counts = first_decisions(a.env, f"{a.agent}:sims={a.sims}", range(a.seeds), a.episodes)
    shown = ", ".join(f"{'query' if q else 'no query'} + action {act}: {n}" for (q, act), n in sorted(counts.items()))
    print(f"{a.agent}, {a.sims:,} simulations, {a.env}, {a.episodes} episodes, seeds 0-{a.seeds - 1}: {shown}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
