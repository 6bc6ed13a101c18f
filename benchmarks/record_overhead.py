#!/usr/bin/env python3
"""What recording costs: a 30-step bandit run with 20,000 simulations a step, with and
without the Rerun recorder; and what an attached observer that does nothing costs.

    python benchmarks/record_overhead.py [--repeats 5] [--sims 20000] [--trials 30]

Configurations (each run end to end through arlkit.runner.run, interleaved, ``--repeats``
times; medians reported):

* ``none``:      no observer (the planner runs each search in one compiled call).
* ``noop``:      a do-nothing Observer (chunk_sims = 0: still one compiled call per search).
* ``noop-500``:  a do-nothing Observer with chunk_sims = 500 (the chunking the recorder asks for).
* ``record``:    RerunRecorder to a temporary .rrd (tree every step, root Q every 500 sims,
                 flushed after every step). Its time includes opening and closing the file.

Then the planner alone: ``SearchPlanner.action_info`` at the first step with no observer
vs with a do-nothing observer attached (same seed, so the same searches).

``import rerun`` is a one-off process cost (paid once by ``arlkit run --record``); it is
measured in a fresh interpreter and reported separately, not in the ratio.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from arlkit.cli.common import load_problem_from_args
from arlkit.observers import Observer
from arlkit.registry import get_registry
from arlkit.runner import run


class Timed(Observer):
    """Wraps an observer and adds up the wall time spent inside its hooks."""

    def __init__(self, inner):
        self.inner = inner
        self.chunk_sims = inner.chunk_sims
        self.seconds = 0.0

    def _call(self, name, *a):
        t0 = time.perf_counter()
        getattr(self.inner, name)(*a)
        self.seconds += time.perf_counter() - t0

    def on_run_start(self, *a):
        self._call("on_run_start", *a)

    def on_search_chunk(self, *a):
        self._call("on_search_chunk", *a)

    def on_decision(self, *a):
        self._call("on_decision", *a)

    def on_step(self, *a):
        self._call("on_step", *a)

    def on_run_end(self, *a):
        self._call("on_run_end", *a)


class Chunked(Observer):
    def __init__(self, chunk_sims: int):
        self.chunk_sims = chunk_sims


def _timed_run(problem, cfg, seed, observers_factory):
    t0 = time.perf_counter()
    observers = observers_factory()
    result = run(problem, cfg, seed=seed, observers=observers)  # the recorder closes its file at the end
    return time.perf_counter() - t0, result


def _planner_calls(cfg, task, seed, observers, calls):
    agent = cfg.build(task, seed)
    if observers:
        agent.attach_observers(observers)
    t0 = time.perf_counter()
    for _ in range(calls):
        agent.action_info(0, task.start_state)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="cost of recording a run to Rerun")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sims", type=int, default=20_000)
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)

    from arlkit_viewer.recorder import RerunRecorder

    problem = load_problem_from_args(f"bandit:trials={args.trials}")
    cfg = get_registry().config("agent", f"bamcp++:sims={args.sims}")
    tmp = Path(tempfile.mkdtemp(prefix="arlkit-bench-"))
    # Warm up: compile the kernels, touch the recorder once.
    run(load_problem_from_args("bandit:trials=3"), get_registry().config("agent", "bamcp++:sims=500"), seed=0,
        observers=[RerunRecorder(tmp / "warm.rrd")])

    configs = {
        "none": lambda: [],
        "noop": lambda: [Observer()],
        "noop-500": lambda: [Chunked(500)],
        "record": lambda: [RerunRecorder(tmp / "run.rrd")],
    }
    times = {k: [] for k in configs}
    returns = {}
    for _ in range(args.repeats):
        for name, make in configs.items():
            dt, res = _timed_run(problem, cfg, args.seed, make)
            times[name].append(dt)
            returns.setdefault(name, res.total_return)
    med = {k: statistics.median(v) for k, v in times.items()}
    size = (tmp / "run.rrd").stat().st_size

    task = problem.task()
    calls = 10
    p_none, p_noop = [], []
    for _ in range(args.repeats):
        p_none.append(_planner_calls(cfg, task, args.seed, [], calls))
        p_noop.append(_planner_calls(cfg, task, args.seed, [Observer()], calls))
    p_none_m, p_noop_m = statistics.median(p_none), statistics.median(p_noop)

    # Time spent inside the recorder's own hooks (less sensitive to other load on the machine).
    hook_s = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        timed = Timed(RerunRecorder(tmp / "hooks.rrd"))
        opened = time.perf_counter() - t0
        run(problem, cfg, seed=args.seed, observers=[timed])
        hook_s.append(opened + timed.seconds)
    hook_m = statistics.median(hook_s)

    imp = subprocess.run([sys.executable, "-c", "import time; t = time.perf_counter(); import rerun; "
                          "print(time.perf_counter() - t)"], capture_output=True, text=True)
    import_s = float(imp.stdout.strip()) if imp.returncode == 0 else float("nan")

    out = {
        "run": f"bandit:trials={args.trials}, bamcp++:sims={args.sims}, seed {args.seed}, {args.repeats} repeats",
        "median_s": {k: round(v, 4) for k, v in med.items()},
        "min_s": {k: round(min(v), 4) for k, v in times.items()},
        "ratio_record_vs_none": round(med["record"] / med["none"], 3),
        "ratio_noop_vs_none": round(med["noop"] / med["none"], 3),
        "ratio_noop500_vs_none": round(med["noop-500"] / med["none"], 3),
        "min_ratio_record_vs_none": round(min(times["record"]) / min(times["none"]), 3),
        "min_ratio_noop_vs_none": round(min(times["noop"]) / min(times["none"]), 3),
        "min_ratio_noop500_vs_none": round(min(times["noop-500"]) / min(times["none"]), 3),
        "same_return": len(set(returns.values())) == 1,
        "recording_bytes": size,
        "planner_first_step_x10_s": {"no observer": round(p_none_m, 4), "noop observer": round(p_noop_m, 4)},
        "ratio_planner_noop_vs_none": round(p_noop_m / p_none_m, 3),
        "min_ratio_planner_noop_vs_none": round(min(p_noop) / min(p_none), 3),
        "import_rerun_s": round(import_s, 3),
        "recorder_hooks_s": round(hook_m, 4),
        "ratio_none_plus_hooks_vs_none": round((med["noop-500"] + hook_m) / med["none"], 3),
    }
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"run: {out['run']}")
    for k in configs:
        print(f"  {k:9s} median {med[k]:.3f}s  (min {min(times[k]):.3f}s)")
    print("ratios to no observer (of the medians; of the fastest runs, less disturbed by other load):")
    print(f"  recording / no recording:           {out['ratio_record_vs_none']:.3f}x   "
          f"(min {out['min_ratio_record_vs_none']:.3f}x)  "
          f"file {size / 1e6:.2f} MB; same return in every config: {out['same_return']}")
    print(f"  do-nothing observer / none:          {out['ratio_noop_vs_none']:.3f}x   "
          f"(min {out['min_ratio_noop_vs_none']:.3f}x)")
    print(f"  do-nothing observer, chunks of 500:  {out['ratio_noop500_vs_none']:.3f}x   "
          f"(min {out['min_ratio_noop500_vs_none']:.3f}x)")
    print(f"planner alone, first step x{calls}: no observer {p_none_m:.3f}s, do-nothing observer "
          f"{p_noop_m:.3f}s -> {out['ratio_planner_noop_vs_none']:.3f}x (min {out['min_ratio_planner_noop_vs_none']:.3f}x)")
    print(f"time inside the recorder (open file + all hooks + close): {hook_m:.3f}s per run "
          f"-> (chunks of 500 + recorder) / none = {out['ratio_none_plus_hooks_vs_none']:.3f}x")
    print(f"import rerun (once per process, not in the ratios): {import_s:.3f}s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
