"""Time the exact solver: enumeration and backward induction, with and without the dense
position tables and the exact reductions (CPU seconds of this process, best of --repeats,
so that other jobs on the machine disturb the figures less than wall time).

    python benchmarks/exact_solve.py                    # the two-arm bandit, T = 50
    python benchmarks/exact_solve.py --env late-fork:n=2 --episodes 30 --repeats 3
"""

from __future__ import annotations

import argparse
import numpy as np

import arlkit
from arlkit.belief import RewardBelief, TransitionBelief
from arlkit.exact import build_model, solve


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="bandit")
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    problem = arlkit.make_problem(args.env, episodes=args.episodes)
    task = problem.task()
    prior = RewardBelief.beta_bernoulli(task), TransitionBelief.known_transitions(task)
    solve(build_model(task, *prior), max_states=10**8)  # compile, untimed
    print("| reductions | look-ups | beliefs | enumerate, CPU s | backward, CPU s | total CPU s |")
    print("|---|---|---|---|---|---|")
    values = {}
    for reduce in (True, False):
        model = build_model(task, *prior, reduce=reduce)
        for dense in (True, False):
            best = None
            for _ in range(args.repeats):
                sol = solve(model, max_states=10**8, dense=dense)
                cpu = sol.enumerate_cpu_s + sol.backward_cpu_s
                if best is None or cpu < best[0]:
                    best = (cpu, sol.enumerate_cpu_s, sol.backward_cpu_s)
            values[(reduce, dense)] = sol.prior_value
            print(f"| {'on' if reduce else 'off'} | {'position table' if dense else 'sort + binary search'} | "
                  f"{sol.num_states:,} | {best[1]:.2f} | {best[2]:.2f} | {best[0]:.2f} |", flush=True)
    assert len({round(v, 12) for v in values.values()}) == 1, values
    print(f"V*(prior) = {next(iter(values.values())):.6f} in every variant")
    return 0


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    raise SystemExit(main())
