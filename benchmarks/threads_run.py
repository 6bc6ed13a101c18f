"""One run at threads=N for each N given, alternated, with the searches' CPU time and critical path.

    python benchmarks/threads_run.py --env early-fork:n=4 --episodes 30 --agent bamcp++:sims=200000 --threads 2,1

For each N (in the order given) one ``arlkit run`` of ``AGENT,threads=N`` (seed 0): its return,
wall time, the searches' wall time, their CPU time (every thread's) and their critical path
(per round of compiled calls, the slowest tree's CPU time; ``info["critical_cpu_s"]``): on a
machine with a free core per thread the search's wall time would be about the critical path,
so on a shared machine the ratio of critical paths is the speed-up to expect on an idle one.
"""

from __future__ import annotations

import argparse
import time

from arlkit import make_agent_config, make_problem
from arlkit.observers import Observer
from arlkit.runner import run


class SearchTimes(Observer):
    """Sums each decision's search wall time, CPU time and critical path."""

    def __init__(self):
        self.wall = self.cpu = self.critical = 0.0

    def on_decision(self, t, state, decision, info):
        self.wall += info.get("search_s", 0.0)
        self.cpu += info.get("search_cpu_s", 0.0)
        self.critical += info.get("critical_cpu_s", 0.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="early-fork:n=4")
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--agent", default="bamcp++:sims=200000")
    ap.add_argument("--threads", default="2,1")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    problem = make_problem(a.env, episodes=a.episodes)
    for n in (int(x) for x in a.threads.split(",")):
        times = SearchTimes()
        started = time.perf_counter()
        result = run(problem, make_agent_config(f"{a.agent},threads={n}"), seed=a.seed, observers=[times])
        print(f"threads={n}: return {result.total_return:g}, {result.queries} queries, wall {time.perf_counter() - started:.1f} s, "
              f"searches: wall {times.wall:.1f} s, CPU {times.cpu:.1f} s, critical path {times.critical:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
