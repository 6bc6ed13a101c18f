"""``arlkit demo``: the default job, a small paper experiment with a recording.

1. One BAMCP++ run on the paper's bandit (p = 0.2, 0.8; c = 0.5; T = 30) recorded for the
   Rerun viewer: its search trees, root Q-values against simulations, and decisions.
2. A small version of the paper's Figure 4 (how often BAMCP and BAMCP++ query at each
   trial, T = 30), written as JSONL, a Markdown report and a PNG.
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["DEMO_SIMS", "DEMO_RUNS", "DEMO_U"]

DEMO_SIMS = 20_000
DEMO_RUNS = 6
DEMO_U = 20.0  # the bandit grid search's choice (results of 'arlkit reproduce tune-bandit')


def _add(p):
    p.add_argument("--out", default="results/demo", help="output folder (default results/demo)")
    p.add_argument("--sims", type=bounded(int, ge=1), default=DEMO_SIMS, help=f"simulations per step (default {DEMO_SIMS})")
    p.add_argument("--runs", type=bounded(int, ge=1), default=DEMO_RUNS, help=f"runs per agent for the figure (default {DEMO_RUNS})")
    p.add_argument("--workers", type=bounded(int, ge=1), default=2, help="parallel runs (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def _cmd(args) -> int:
    from arlkit import make_agent_config, make_problem, run
    from arlkit.experiments import reproduce
    from arlkit_viewer.recorder import RerunRecorder

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    spec = f"bamcp++:sims={args.sims},u={DEMO_U}"
    rrd = out / "bandit-bamcp++.rrd"
    print(f"[1/2] recording one BAMCP++ run on the bandit (T = 30, {args.sims} simulations a step) ...",
          file=sys.stderr, flush=True)
    result = run(make_problem("bandit", episodes=30), make_agent_config(spec), seed=0, agent_name=spec,
                 observers=[RerunRecorder(rrd)])
    print(f"      return {result.total_return:g} with {result.queries} queries "
          f"(queried at trials {[int(t) + 1 for t in result.queried.nonzero()[0]]})")
    print("      for reference: the optimal policy earns 24 in expectation, random 15; the recording's "
          "decision log shows why each query was or was not paid for")
    print(f"[2/2] Figure 4 at T = 30: {args.runs} runs each of BAMCP and BAMCP++ ...", file=sys.stderr, flush=True)
    summary = reproduce("fig4", budget="small", out=out / "fig4",
                        overrides={"sims": args.sims, "runs": args.runs, "horizons": [30]},
                        workers=args.workers, progress=not args.quiet, command="arlkit demo")
    report = summary.get("report") or {}
    print(f"      {summary['ran']} runs in {summary.get('wall_s', 0):.0f} s")
    for key in ("markdown", "pngs", "rrd"):
        if report.get(key):
            print(f"      {key}: {report[key]}")
    print(f"recording: {rrd}   (open it with: arlkit view {rrd}   or, without a display: arlkit view {rrd} --web)")
    print(f"figure 4 results: {out / 'fig4'}")
    return 0


from arlkit.cli import bounded  # noqa: E402

add_arguments, handle = _add, _cmd
