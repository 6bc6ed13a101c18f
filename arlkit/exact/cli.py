"""The ``arlkit evaluate`` command (the Python API is :func:`arlkit.evaluate`)."""

from __future__ import annotations

import json
import math
import sys

from arlkit.cli import add_horizon_args, bounded, result_stream, runs_arg, workers_arg
from arlkit.evaluate import evaluate

__all__ = ["add_evaluate", "cmd_evaluate"]


def _add_evaluate(p):
    p.add_argument("--env", required=True, help="environment spec with known transitions, e.g. bandit or late-fork:n=2")
    p.add_argument("--agent", required=True, help="agent spec, e.g. bamcp++ or first-n:n=2")
    add_horizon_args(p, "number of episodes (trials for the bandit)")
    p.add_argument("--draws", type=runs_arg, default=100, help="problems drawn from the prior (default 100)")
    p.add_argument("--seed", type=bounded(int, ge=0), default=0, help="base seed; draw i uses (seed, i) (default 0)")
    p.add_argument("--workers", type=workers_arg, default=1, help="worker processes (default 1)")
    p.add_argument("--reference", default="bayes-optimal",
                   help="the exact reference and its prior (default bayes-optimal; e.g. "
                        "bayes-optimal:reward_alpha=1,reward_beta=1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _cmd_evaluate(args) -> int:
    bar = None
    progress = None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=args.draws, unit="run", file=sys.stderr, leave=False)
        progress = bar.update
    try:
        res = evaluate(args.env, args.agent, episodes=args.episodes, steps=args.steps, cost=args.cost,
                       draws=args.draws, seed=args.seed, workers=args.workers, reference=args.reference,
                       progress=progress)
    finally:
        if bar is not None:
            bar.close()
    if args.json:
        print(json.dumps(res.to_dict()), file=result_stream())
        return 0
    se = "n/a" if not math.isfinite(res.se) else f"{res.se:.3f}"
    print(f"env {res.env}  agent {res.agent}  episodes {res.episodes} ({res.steps} steps, c={res.cost:g})  "
          f"draws {res.draws}  seed {res.seed}")
    print(f"agent return    {res.mean_return:9.3f}   ({res.queries.mean():.2f} queries per run)")
    print(f"Bayes-optimal   {res.mean_bayes:9.3f}   ({res.bayes_queries.mean():.2f} expected queries; exact "
          f"expectation on the same draws)")
    print(f"difference      {res.diff:9.3f}   SE {se}   ratio {res.ratio:.3f}")
    print(f"V*(prior)       {res.prior_value:9.3f}   ({res.belief_states:,} belief states)  wall {res.wall_s:.1f}s")
    return 0


add_evaluate, cmd_evaluate = _add_evaluate, _cmd_evaluate  # registered by the exact plugin
