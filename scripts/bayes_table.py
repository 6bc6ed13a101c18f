"""Print the table of the Bayes-optimal policy (docs/quality.md) on the paper's bandit.

For each horizon T: V*(prior) (the Bayes-optimal expected return over arm means drawn from
Beta(0.5, 0.5)), the Bayes policy's exact expected return and expected number of queries on
p = (0.2, 0.8), its return with the arms swapped (the prior cannot tell the arms apart, so
which one it tries first is the tie rule's choice: the lowest action), the trials at which it
may query on p (with the probability), the paper's
Figure 3 reference line 0.8T - 1.5 ("optimal minus three queries": 0.8T - 3c with c = 0.5),
and the number of belief states solved. Solve times go to stderr (they vary from run to run;
the table does not).

    python scripts/bayes_table.py                       # T = 5, 10, 15, 20, 25, 30, 40, 50
    python scripts/bayes_table.py --horizons 5,10 --p "0.2;0.8" --cost 0.5
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import arlkit

HORIZONS = (5, 10, 15, 20, 25, 30, 40, 50)
HEADER = ("| T | V*(prior) | Bayes return on p = (0.2, 0.8) | expected queries | return, arms swapped "
          "| queries at trial (probability) | 0.8T - 1.5 | belief states |")
RULE = "|---|---|---|---|---|---|---|---|"


def row(T: int, p: str = "0.2;0.8", cost: float = 0.5) -> tuple[str, dict]:
    """One Markdown row and the numbers in it."""
    problem = arlkit.make_problem(f"bandit:p={p}", episodes=T, cost=cost)
    started = time.perf_counter()
    solution = arlkit.make_agent_config("bayes-optimal").solution(problem.task())
    fwd = solution.evaluate(problem.reward_means)
    swapped = solution.evaluate(problem.reward_means[:, ::-1])
    elapsed = time.perf_counter() - started
    where = ", ".join(f"{t + 1} ({q:.2f})" if q >= 0.005 else f"{t + 1} (<0.01)"
                      for t, q in enumerate(fwd.query_prob) if q > 1e-12) or "none"
    reference = 0.8 * T - 3 * cost
    nums = {"T": T, "prior_value": solution.prior_value, "return": fwd.expected_return,
            "queries": fwd.expected_queries, "swapped_return": swapped.expected_return, "query_prob": fwd.query_prob,
            "states": solution.num_states, "seconds": elapsed, "reference": reference}
    text = (f"| {T} | {solution.prior_value:.3f} | {fwd.expected_return:.3f} | {fwd.expected_queries:.3f} | "
            f"{swapped.expected_return:.3f} | {where} | {reference:.1f} | {solution.num_states:,} |")
    return text, nums


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", default=",".join(map(str, HORIZONS)), help="comma-separated T")
    ap.add_argument("--p", default="0.2;0.8", help="true arm means (default 0.2;0.8)")
    ap.add_argument("--cost", type=float, default=0.5, help="query cost (default 0.5)")
    args = ap.parse_args(argv)
    print(HEADER)
    print(RULE)
    for T in (int(x) for x in args.horizons.split(",")):
        text, nums = row(T, args.p, args.cost)
        print(text, flush=True)
        print(f"T={T}: {nums['states']:,} belief states solved and evaluated in {nums['seconds']:.2f} s",
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    sys.exit(main())
