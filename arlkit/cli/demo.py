"""``arlkit demo``: the default job, a small paper experiment with a recording that explains itself.

1. One BAMCP++ run on the paper's bandit (p = 0.2, 0.8; c = 0.5; T = 30; ``--seed S``)
   recorded for the Rerun viewer (the ``rerun`` observer of the viewer plugin, when it is
   installed): its search trees, root Q-values against simulations, the value of each query
   and the decisions.
2. The same configuration on ``--seeds`` seeds (0, 1, ...): the recorded run's return beside
   their mean and spread, and beside the Bayes-optimal expectation on this bandit (the exact
   solver's forward evaluation under the agent's prior); then one sentence, built from the
   recorded run's decision log, saying why it queried and what it committed to.
3. A small version of the paper's Figure 4 (how often BAMCP and BAMCP++ query at each
   trial, T = 30), written as JSONL, a Markdown report and a PNG.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from arlkit.observers import Observer

__all__ = ["DEMO_SIMS", "DEMO_RUNS", "DEMO_SEEDS", "DEMO_TRIALS", "DecisionLog", "run_story",
           "add_arguments", "handle"]

DEMO_SIMS = 20_000
DEMO_RUNS = 6
DEMO_SEEDS = 8
DEMO_TRIALS = 30


class DecisionLog(Observer):
    """Keeps what the run's decision log is made of: each decision with its evidence's root
    statistics and posterior, and each step's outcome (``decisions[t]``, ``steps[t]``)."""

    def __init__(self):
        self.decisions: list[dict[str, Any]] = []
        self.steps: list = []
        self.regular_rl = False

    def on_run_start(self, info):
        self.regular_rl = bool(getattr(info.get("task"), "regular_rl", False))

    def on_decision(self, t, state, decision, info):
        from arlkit.explain import explain_decision, value_of_information

        keep = {k: np.asarray(info[k]).copy() for k in ("root_q", "root_visits", "root_q_se", "reward_means")
                if info.get(k) is not None}
        keep["sims"] = info.get("sims")
        self.decisions.append({"t": int(t), "state": int(state), "query": bool(decision[0]),
                               "action": int(decision[1]), "voi": value_of_information(info, int(decision[1])),
                               "text": explain_decision(t, state, bool(decision[0]), int(decision[1]), info,
                                                        self.regular_rl), **keep})

    def on_step(self, record, agent):
        self.steps.append(record)


def _trials(ts) -> str:
    ts = [t + 1 for t in ts]
    return ", ".join(map(str, ts[:-1])) + (" and " if len(ts) > 1 else "") + str(ts[-1]) if ts else ""


def run_story(log: DecisionLog, arm_means=None) -> str:
    """One sentence from a bandit run's decision log: where it queried and what it saw, why
    it stopped (the value of a query at the first step without one, from the evidence), and
    the arm it committed to (with the posterior means it held then)."""
    steps = log.steps
    queried = [r.t for r in steps if r.query]
    if not queried:
        d0 = log.decisions[0] if log.decisions else None
        why = ""
        if d0 is not None and d0.get("voi") is not None:
            why = f" (at trial 1 a query was worth {d0['voi'].diff:+.3f} to the planner, net of its cost)"
        arm = _committed(steps, 0)
        return f"It never queried{why} and played mostly arm {arm}{_arm_note(arm, arm_means)}."
    seen: dict[int, list[int]] = {}
    for r in steps:
        if r.query:
            seen.setdefault(r.action, []).append(int(round(float(r.observed_reward or 0.0))))
    saw = " and ".join(f"{', '.join(map(str, v))} from arm {a}{_arm_note(a, arm_means, short=True)}"
                       for a, v in sorted(seen.items(), key=lambda kv: queried.index(
                           next(r.t for r in steps if r.query and r.action == kv[0]))))
    last = queried[-1]
    sentence = f"It queried at trial{'s' if len(queried) > 1 else ''} {_trials(queried)} and saw {saw}"
    after = [d for d in log.decisions if d["t"] > last]
    if not after:
        return sentence + "; the run ended there."
    d = after[0]
    why = ""
    voi = d.get("voi")
    if voi is not None:
        a = d["action"]
        noise = ""
        if voi.within_noise is not None:
            noise = ", within noise" if voi.within_noise else f", {abs(voi.z):.1f} SE below zero" if voi.diff < 0 else \
                f", {voi.z:.1f} SE above zero"
            noise = f" ± {voi.se:.3f}{noise}"
        why = (f"at trial {d['t'] + 1} a query was worth {voi.diff:+.3f}{noise} to the planner "
               f"(Q(1,{a}) - Q(0,{a}), the cost included), so ")
    arm = _committed(steps, last + 1)
    notes = []
    if arm_means is not None:
        notes.append(f"p = {float(arm_means[arm]):g}")
    means = d.get("reward_means")
    if means is not None and means.shape[0] >= 1:
        notes.append("posterior means " + ", ".join(f"{means[0, b]:.2f}" for b in range(means.shape[1])))
    which = ""
    if arm_means is not None:
        which = ", the better arm" if arm == int(np.argmax(arm_means)) else ", the worse arm"
    return (f"{sentence}; {why}it stopped querying and committed to arm {arm}{which}"
            + (f" ({'; '.join(notes)})" if notes else "") + ".")


def _committed(steps, start: int) -> int:
    acts = [r.action for r in steps[start:]] or [r.action for r in steps]
    return int(np.bincount(acts).argmax())


def _arm_note(arm: int, arm_means, short: bool = False) -> str:
    if arm_means is None:
        return ""
    p = float(arm_means[arm])
    if short:
        return f" (p = {p:g})"
    best = int(np.argmax(arm_means))
    return f", {'the better arm' if arm == best else 'the worse arm'} (p = {p:g})"


def add_arguments(p):
    from arlkit.cli.common import bounded, runs_arg, workers_arg

    p.add_argument("--out", default="results/demo", help="output folder (default results/demo)")
    p.add_argument("--seed", type=bounded(int, ge=0), default=0, help="the recorded run's seed (default 0)")
    p.add_argument("--seeds", type=runs_arg, default=DEMO_SEEDS,
                   help=f"runs of the same configuration (seeds 0..N-1) for the mean and spread (default {DEMO_SEEDS})")
    p.add_argument("--sims", type=bounded(int, ge=1), default=DEMO_SIMS,
                   help=f"simulations per step (default {DEMO_SIMS})")
    p.add_argument("--runs", type=runs_arg, default=DEMO_RUNS,
                   help=f"runs per agent for the figure (default {DEMO_RUNS})")
    p.add_argument("--workers", type=workers_arg, default=2, help="parallel runs (default 2)")
    p.add_argument("--no-figure", action="store_true", help="skip the small Figure 4")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def _recorder(path: Path):
    """The viewer plugin's ``rerun`` observer for ``path``, or (None, why not)."""
    from arlkit.registry import get_registry

    reg = get_registry()
    if "rerun" not in reg.components("observer"):
        return None, "no recording: the viewer plugin (arlkit_viewer), which registers the rerun observer, is missing"
    from arlkit.cli.run import record_observer

    return record_observer(reg, str(path)), ""


def handle(args) -> int:
    from arlkit import make_agent_config, make_problem, run
    from arlkit.registry import get_registry
    from arlkit.cli.run import run_seed, seed_summary
    from arlkit.workers import map_jobs

    say = (lambda *a: None) if (args.quiet or args.json) else (lambda *a: print(*a, file=sys.stderr, flush=True))
    from arlkit.experiments.files import claim_folder

    # arlkit's own folder, a new one or an empty one (fig4/ inside is claimed by reproduce)
    out = claim_folder(Path(args.out), "--out", may_hold=("fig4",))
    spec = f"bamcp++:sims={args.sims}"  # arlkit's defaults: no per-task key
    env = "bandit"
    env_config = get_registry().config("environment", env)
    problem = make_problem(env_config, episodes=DEMO_TRIALS)
    config = make_agent_config(spec)
    arms = problem.reward_means[0]
    rrd = out / "bandit-bamcp++.rrd"
    recorder, why_not = _recorder(rrd)
    log = DecisionLog()
    say(f"[1/3] recording one BAMCP++ run on the bandit (p = {arms[0]:g}, {arms[1]:g}; T = {DEMO_TRIALS}; "
        f"{args.sims} simulations a step; seed {args.seed}) ...")
    result = run(problem, config, seed=args.seed, agent_name=spec,
                 observers=[log] + ([recorder] if recorder is not None else []))
    say(f"[2/3] the same configuration on seeds 0-{args.seeds - 1} ...")
    others = [s for s in range(args.seeds) if s != args.seed]  # the recorded run is one of them already
    rows = map_jobs(run_seed, [(env_config, DEMO_TRIALS, None, None, config, spec, s) for s in others], args.workers) if others else []
    if args.seed < args.seeds:
        rows.append({"seed": args.seed, "return": float(result.total_return), "earned": float(result.earned),
                     "queries": int(result.queries), "steps": int(result.steps), "wall_s": round(result.wall_s, 4)})
        rows.sort(key=lambda r: r["seed"])
    summary = seed_summary(rows)
    bayes = _bayes(problem, spec)
    story = run_story(log, arms)
    fig = None
    if not args.no_figure:
        say(f"[3/3] Figure 4 at T = {DEMO_TRIALS}: {args.runs} runs each of BAMCP, BAMCP++ and the exact "
            "Bayes-optimal agent ...")
        from arlkit.experiments import reproduce

        fig = reproduce("fig4", budget="small", out=out / "fig4",
                        overrides={"sims": args.sims, "runs": args.runs, "horizons": [DEMO_TRIALS]},
                        workers=args.workers, progress=False if (args.quiet or args.json) else None,
                        command="arlkit demo")
    queried = [int(t) + 1 for t in result.queried.nonzero()[0]]
    if args.json:
        doc = {"agent": spec, "env": env, "trials": DEMO_TRIALS, "seed": args.seed,
               "recorded": {"return": result.total_return, "earned": result.earned, "queries": result.queries,
                            "queried_trials": queried},
               "seeds": rows, "summary": summary, "bayes_optimal": bayes, "optimal": float(arms.max() * DEMO_TRIALS),
               "random": float(arms.mean() * DEMO_TRIALS), "story": story,
               "recording": str(rrd) if recorder is not None else None, "note": why_not or None,
               "figure": None if fig is None else {"runs": fig["ran"], "out": str(out / "fig4"),
                                                    "report": (fig.get("report") or {}).get("markdown")}}
        from arlkit.cli.common import result_stream

        print(json.dumps(doc), file=result_stream())
        return 0
    sd = "n/a" if summary["sd"] is None else f"{summary['sd']:.1f}"
    print(f"BAMCP++ ({spec}) on the bandit p = ({arms[0]:g}, {arms[1]:g}), T = {DEMO_TRIALS}, c = "
          f"{problem.query_cost:g}:")
    print(f"  recorded run (seed {args.seed}): return {result.total_return:g} (earned {result.earned:g}, "
          f"{result.queries} quer{'y' if result.queries == 1 else 'ies'}"
          + (f" at trial{'s' if len(queried) > 1 else ''} {', '.join(map(str, queried))}" if queried else "") + ")")
    print(f"  over seeds 0-{args.seeds - 1}: mean {summary['mean']:.1f}, SD {sd}, min {summary['min']:g}, "
          f"max {summary['max']:g} ({summary['queries_mean']:.1f} queries on average)")
    if bayes is not None:
        print(f"  Bayes-optimal on this bandit: {bayes['expected_return']:.1f} expected "
              f"({bayes['expected_queries']:.1f} queries; exact, under the same prior); the optimal policy that knows "
              f"the arms earns {arms.max() * DEMO_TRIALS:g}, random {arms.mean() * DEMO_TRIALS:g}")
    print(f"  why: {story}")
    if recorder is not None:
        print(f"recording: {rrd}   (open it with: arlkit view {rrd}   or, without a display: arlkit view {rrd} --web)")
    else:
        print(why_not)
    if fig is not None:
        report = fig.get("report") or {}
        print(f"figure 4: {fig['ran']} runs in {fig.get('wall_s', 0):.0f} s; results in {out / 'fig4'}"
              + (f"; report {report['markdown']}" if report.get("markdown") else ""))
    return 0


def _bayes(problem, spec: str) -> dict | None:
    """The Bayes-optimal policy's exact expected return and queries on ``problem`` under the
    prior of ``spec``'s belief (None when the exact solver does not apply)."""
    from arlkit.agents.base import build_belief
    from arlkit.errors import ArlkitError
    from arlkit.exact import solve_cached
    from arlkit.registry import get_registry

    reg = get_registry()
    task = problem.task()
    try:
        belief = build_belief(reg, reg.config("agent", spec), task)
        solution = solve_cached(task, belief.rewards, belief.transitions)
    except ArlkitError:
        return None
    fwd = solution.evaluate(problem.reward_means)
    value = float(fwd.expected_return)
    return {"expected_return": value, "expected_queries": float(fwd.expected_queries),
            "prior_value": float(solution.prior_value)} if math.isfinite(value) else None
