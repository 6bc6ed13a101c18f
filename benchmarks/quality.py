"""Quality checks for the planners (issue 3): mean return and query behaviour over seeds.

    python benchmarks/quality.py --env bandit --episodes 30 --agent bamcp++:sims=200000 --seeds 20

Prints one JSON line: mean and SD of the return, mean queries, the fraction of runs that
queried at the first step, and the per-step query probability.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np


def _one(args):
    env, episodes, steps, agent, seed = args
    from arlkit import make_agent_config, make_problem, run

    problem = make_problem(env, episodes=episodes, steps=steps)
    res = run(problem, make_agent_config(agent), seed=seed, agent_name=agent)
    return res.total_return, res.queried.astype(int).tolist(), res.states.tolist()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", required=True)
    ap.add_argument("--agent", required=True)
    ap.add_argument("--episodes", type=int)
    ap.add_argument("--steps", type=int)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    jobs = [(a.env, a.episodes, a.steps, a.agent, s) for s in range(a.seeds)]
    with ProcessPoolExecutor(a.workers) as ex:
        out = list(ex.map(_one, jobs))
    rets = np.array([o[0] for o in out])
    queried = np.array([o[1] for o in out])
    states = np.array([o[2] for o in out])
    q_states = sorted(set(states[queried == 1].tolist()))
    print(json.dumps({"env": a.env, "episodes": a.episodes, "steps": a.steps, "agent": a.agent, "seeds": a.seeds,
                      "mean_return": round(float(rets.mean()), 3), "sd_return": round(float(rets.std(ddof=1)), 3)
                      if a.seeds > 1 else 0.0, "mean_queries": float(queried.sum(1).mean()),
                      "query_at_first_step": float(queried[:, 0].mean()),
                      "states_queried": q_states,
                      "query_prob_per_step": np.round(queried.mean(0), 2).tolist(),
                      "wall_s": round(time.perf_counter() - t0, 1)}))


if __name__ == "__main__":
    main()
