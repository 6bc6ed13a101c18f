"""The ``arlkit evaluate`` command (the Python API is :func:`arlkit.evaluate`,
:func:`arlkit.evaluate_agents` and :func:`arlkit.evaluation.ablate`).

One ``--agent`` prints its gap to the Bayes-optimal policy; several (``--agent A --agent B``,
``--label NAME=SPEC`` for an agent with a name of its own) run on the same draws and run seeds
and print a table with each agent's paired difference to the first; ``--ablate SPEC`` swaps
each of SPEC's own parts back to its preset's, one at a time.
"""

from __future__ import annotations

import json
import math
import sys

from arlkit.cli.common import AgentListAction, add_horizon_args, bounded, parse_label, result_stream, runs_arg, workers_arg
from arlkit.errors import ArlkitError
from arlkit.evaluation import ablate, evaluate_agents

__all__ = ["add_evaluate", "cmd_evaluate"]

def _add_evaluate(p):
    p.add_argument("--env", required=True, help="environment spec with known transitions, e.g. bandit or late-fork:n=2")
    p.add_argument("--agent", dest="agents", action=AgentListAction, metavar="SPEC",
                   help="agent spec, e.g. bamcp++ or first-n:n=2; repeat for a paired comparison of several "
                        "on the same draws and seeds (one flag each: specs contain commas)")
    p.add_argument("--label", dest="agents", action=AgentListAction, type=parse_label, metavar="NAME=SPEC",
                   help="an agent with a name of its own (e.g. mine=bamcp++:selection=minmax), in order with --agent")
    p.add_argument("--ablate", metavar="SPEC",
                   help="evaluate SPEC and SPEC with each of its own parts swapped back to its preset's, one at a "
                        "time: which part moves the ratio and the queries most")
    add_horizon_args(p, "number of episodes (trials for the bandit)")
    p.add_argument("--draws", type=runs_arg, default=100, help="problems drawn from the prior (default 100)")
    p.add_argument("--seed", type=bounded(int, ge=0), default=0, help="base seed; draw i uses (seed, i) (default 0)")
    p.add_argument("--workers", type=workers_arg, default=1, help="worker processes (default 1)")
    p.add_argument("--reference", default="bayes-optimal",
                   help="the exact reference and its prior (default bayes-optimal; e.g. "
                        "bayes-optimal:reward_alpha=1,reward_beta=1)")
    p.add_argument("--json", action="store_true", help="print one JSON object, with the per-draw arrays")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _fmt(x: float, spec: str) -> str:
    return "n/a" if not math.isfinite(x) else format(x, spec)


def _header(res) -> str:
    return (f"env {res.env}  episodes {res.episodes} ({res.steps} steps, c={res.cost:g})  draws {res.draws}  "
            f"seed {res.seed}")


def _print_one(res) -> None:
    se = "n/a" if not math.isfinite(res.se) else f"{res.se:.3f}"
    print(f"env {res.env}  agent {res.agent}  episodes {res.episodes} ({res.steps} steps, c={res.cost:g})  "
          f"draws {res.draws}  seed {res.seed}")
    print(f"agent return    {res.mean_return:9.3f}   ({res.queries.mean():.2f} queries per run)")
    print(f"Bayes-optimal   {res.mean_bayes:9.3f}   ({res.bayes_queries.mean():.2f} expected queries; exact "
          f"expectation on the same draws)")
    print(f"difference      {res.diff:9.3f}   SE {se}   ratio {res.ratio:.3f}")
    print(f"V*(prior)       {res.prior_value:9.3f}   ({res.belief_states:,} belief states)  wall {res.wall_s:.1f}s")


def _print_table(comparison) -> None:
    """Every agent's row and its paired difference to the first (same draws, same run seeds)."""
    results, labels = comparison.results, comparison.labels
    first = results[0]
    width = max(len("Bayes-optimal"), *(len(lab) for lab in labels))
    print(_header(first) + "  (every agent on the same draws and run seeds)")
    print(f"{'agent':<{width}}  {'return':>8} {'ratio':>6} {'queries':>7}   {'diff to ' + labels[0]}")
    print(f"{'Bayes-optimal':<{width}}  {first.mean_bayes:>8.3f} {1:>6.3f} {first.bayes_queries.mean():>7.2f}   "
          f"(exact expectation)")
    for k, (res, label) in enumerate(zip(results, labels)):
        row = f"{label:<{width}}  {res.mean_return:>8.3f} {_fmt(res.ratio, '.3f'):>6} {res.queries.mean():>7.2f}   "
        if k == 0:
            row += "-"
        else:
            d = comparison.paired(k)
            row += (f"{d.mean:+.3f}  SE {_fmt(d.se, '.3f')}  95% [{_fmt(d.low, '+.3f')}, {_fmt(d.high, '+.3f')}]")
        print(row.rstrip())
    print(f"V*(prior) {first.prior_value:.3f} ({first.belief_states:,} belief states)  wall {comparison.wall_s:.1f}s")
    for k, label in enumerate(labels):
        if label != results[k].agent:
            print(f"  {label} = {results[k].agent}")


def _print_ablation(abl) -> None:
    comparison = abl.comparison
    _print_table(comparison)
    base = comparison.results[0]
    print(f"ablation of {abl.spec} (preset {abl.preset}): each row swaps one part back to the preset's")
    width = max(len(f"{key}: {mine} -> {part}") for key, mine, part in abl.swaps)
    for k, (key, mine, part) in enumerate(abl.swaps):
        d_ratio, d_q = abl.moved(k)
        print(f"  {key + ': ' + mine + ' -> ' + part:<{width}}  ratio {_fmt(base.ratio, '.3f')} -> "
              f"{_fmt(comparison.results[k + 1].ratio, '.3f')} ({_fmt(d_ratio, '+.3f')})  queries "
              f"{base.queries.mean():.2f} -> {comparison.results[k + 1].queries.mean():.2f} ({d_q:+.2f})")
    r, q = abl.most("ratio"), abl.most("queries")
    print(f"moves the ratio most: {abl.swaps[r][0]} ({_fmt(abl.moved(r)[0], '+.3f')}); the queries most: "
          f"{abl.swaps[q][0]} ({abl.moved(q)[1]:+.2f})")


def _cmd_evaluate(args) -> int:
    agents = args.agents or []
    if args.ablate is not None and agents:
        raise ArlkitError("--ablate SPEC evaluates SPEC and its variants: give it without --agent/--label")
    if args.ablate is None and not agents:
        raise ArlkitError("evaluate needs --agent SPEC (repeat it, or --label NAME=SPEC, for a paired "
                          "comparison) or --ablate SPEC")
    runs = args.draws * max(len(agents), 1)
    bar = None
    progress = None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=runs, unit="run", file=sys.stderr, leave=False)
        progress = bar.update
    common = dict(episodes=args.episodes, steps=args.steps, cost=args.cost, draws=args.draws, seed=args.seed,
                  workers=args.workers, reference=args.reference, progress=progress)
    try:
        if args.ablate is not None:
            abl = ablate(args.env, args.ablate, **common)
            comparison = abl.comparison
        else:
            abl = None
            comparison = evaluate_agents(args.env, [spec for _, spec in agents],
                                         labels=[label for label, _ in agents], **common)
    finally:
        if bar is not None:
            bar.close()
    if args.json:
        if len(comparison) == 1:
            out = comparison.results[0].to_dict(per_draw=True)
            out["label"] = comparison.labels[0]
        else:
            out = comparison.to_dict(per_draw=True)
        if abl is not None:
            out["ablation"] = {"spec": abl.spec, "preset": abl.preset,
                               "swaps": [{"part": key, "from": mine, "to": part, "ratio_change": _num(d_r),
                                          "queries_change": d_q}
                                         for k, (key, mine, part) in enumerate(abl.swaps)
                                         for d_r, d_q in [abl.moved(k)]],
                               "moves_ratio_most": abl.swaps[abl.most("ratio")][0],
                               "moves_queries_most": abl.swaps[abl.most("queries")][0]}
        print(json.dumps(out), file=result_stream())
        return 0
    if abl is not None:
        _print_ablation(abl)
    elif len(comparison) == 1:
        _print_one(comparison.results[0])
    else:
        _print_table(comparison)
    return 0


def _num(x: float):
    return float(x) if math.isfinite(x) else None


add_evaluate, cmd_evaluate = _add_evaluate, _cmd_evaluate  # registered by the exact plugin
