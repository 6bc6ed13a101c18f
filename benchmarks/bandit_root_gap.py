"""Root Q at the first step of the ARL bandit (Figure 3's p = 0.2, 0.8, c = 0.5) against the exact Q*.

    python benchmarks/bandit_root_gap.py T SEEDS U     # e.g. 20 8 20: bamcp++-paper, u=20, 200,000 simulations

Prints the exact Bayes-optimal Q* of querying and not querying (the solver `arlkit evaluate`
uses), then each seed's root Q of both kinds after one search and whether the first step
queries, and the mean estimated gap with its SE (issue 21, item 4: why Figure 3's
`bamcp++-paper` earns what random earns at T = 20).
"""

import sys

import numpy as np

from arlkit import make_agent_config, make_problem
from arlkit.registry import build_component
from arlkit.runner import derive_seeds


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    T, seeds, u = int(argv[0]), int(argv[1]), argv[2]
    prob = make_problem("bandit", episodes=T)
    task = prob.task()
    sol = make_agent_config("bayes-optimal").solution(task)
    qs = sol.q_values(0, 0)
    print(f"T={T} exact Q*: no query {np.nanmax(qs[0]):.3f}, query {np.nanmax(qs[1]):.3f}, gap {np.nanmax(qs[1]) - np.nanmax(qs[0]):+.3f}")
    cfg = make_agent_config(f"bamcp++-paper:sims=200000,u={u},k=10")
    gaps, firsts = [], []
    for seed in range(seeds):
        _, agent_seed = derive_seeds(seed)
        agent = build_component(cfg, task, agent_seed)
        decision, info = agent.action_info(0, 0)
        q = np.asarray(info["root_q"], dtype=float)
        gaps.append(np.nanmax(q[1]) - np.nanmax(q[0])); firsts.append(int(decision[0]))
        print(f"seed {seed}: root Q no query {np.nanmax(q[0]):.3f}, query {np.nanmax(q[1]):.3f}, first step queries: {bool(decision[0])}")
    g = np.array(gaps)
    print(f"bamcp++-paper u={u}, 200,000 sims, T={T}: estimated gap {g.mean():+.3f} [SE {g.std(ddof=1)/np.sqrt(len(g)):.3f}] over {len(g)} seeds; first-step query in {sum(firsts)} of {len(g)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
