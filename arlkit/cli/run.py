"""The ``run`` command (registered by the built-in ``commands`` plugin).

``arlkit run`` runs one agent on one environment for one seed, or for many (``--seeds 0-9``,
``--workers`` for parallel seeds: each seed is an independent run, so the numbers do not
depend on the worker count). Its ``--json`` holds the resolved configuration (every key's
value the run used, parts included); a key that has no effect on the task is a warning; a
search that stopped at the node bound ``max_nodes`` is said in the text and the JSON.
"""

from __future__ import annotations

import contextlib
import math
import os
import shlex
import stat
import sys
import time
from typing import Any

import numpy as np

from arlkit.cli.common import (add_horizon_args, all_finite, bounded, finite_json,
                               output_path, parse_seeds, result_stream, workers_arg)
from arlkit.errors import ArlkitError
from arlkit.observers import OBSERVER_ERRORS, Observer
from arlkit.workers import map_jobs

__all__ = ["add_run", "cmd_run", "SearchLimits", "record_observer", "run_seed", "seed_summary", "seeds_text",
           "check_distinct_outputs"]


def add_run(p):
    p.add_argument("--env", required=True, help="environment spec, e.g. late-fork:n=4")
    p.add_argument("--agent", required=True, help="agent spec, e.g. bamcp++:sims=20000")
    add_horizon_args(p)
    s = p.add_mutually_exclusive_group()
    s.add_argument("--seed", type=bounded(int, ge=0), default=None, help="run seed (default 0)")
    s.add_argument("--seeds", type=parse_seeds, default=None, metavar="A-B|N|LIST",
                   help="run every seed: a range 0-9, a count 10 (seeds 0..9) or a list 3,5,8; prints a row per "
                        "seed and the mean, SD, SE")
    p.add_argument("--workers", type=workers_arg, default=1,
                   help="with --seeds: parallel worker processes (default 1; the numbers do not depend on it)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--per-step", action="store_true", help="with --json: include per-step arrays")
    p.add_argument("--record", metavar="FILE.rrd", type=output_path,
                   help="write a Rerun recording of the run (short for --observer rerun:path=FILE.rrd)")
    p.add_argument("--tree-every", type=bounded(int, ge=0), default=None,
                   help="with --record: also log the tree every K simulations (0: once per step)")
    p.add_argument("--save-tree", metavar="DIR", type=output_path,
                   help="save every step's whole search tree into DIR (step-NNNNNN.npz, its arrays, and "
                        "step-NNNNNN.json, its header; arlkit.search.treefile.load_tree reads one back)")
    p.add_argument("--observer", action="append", default=[], metavar="SPEC",
                   help="attach an observer component by spec (repeatable), e.g. rerun:path=run.rrd")
    p.add_argument("--observer-errors", choices=OBSERVER_ERRORS, default="stop",
                   help="an observer that raises: stop the run (exit 2; the other observers are closed with the "
                        "steps done, the default) or warn and run on without it")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


class SearchLimits(Observer):
    """Counts the real steps whose search stopped early at the planner's node bound. It reads
    the planner's ``stopped_early`` after each step, so it needs no evidence: a run with only
    this observer attached takes the planner's ``act`` path, which copies nothing."""

    wants_evidence = False

    def __init__(self):
        self.stopped_steps: list[int] = []

    def on_step(self, record, agent):
        if getattr(agent, "stopped_early", False):
            self.stopped_steps.append(int(record.t))


def record_observer(registry, path: str, tree_every: int | None = None):
    """The ``rerun`` observer for ``--record PATH`` (the viewer plugin registers it)."""
    from arlkit.registry import build_component
    from arlkit.spec import config_from_values

    comp = registry.components("observer").get("rerun")
    if comp is None:
        failed = [f"{p}: {e}" for p, e in registry.errors if p.split(" ")[0] == "viewer"]
        raise ArlkitError("--record needs the 'rerun' observer, which the viewer plugin (arlkit_viewer) registers, "
                          + (f"and it failed to load ({failed[0]})" if failed else "and it is not installed")
                          + "; run without --record, or reinstall arlkit with its viewer")
    values: dict[str, Any] = {"path": path}
    if tree_every is not None:
        values["tree_every"] = int(tree_every)
    return build_component(config_from_values(comp.config, values, owner="rerun"), registry=registry)


def check_distinct_outputs(outputs: list[tuple[str, str | None]]) -> None:
    """Refuse two outputs of one command on the same file (``--record o.rrd`` and
    ``--observer rerun:path=o.rrd``): two writers would interleave into one unreadable file.
    ``outputs`` lists ``(flag, path)``; a ``None`` path writes nothing, and a device
    (``/dev/null``) may take any number of writers."""
    seen: dict[str, str] = {}
    for flag, path in outputs:
        if not isinstance(path, str) or not path:
            continue
        real = os.path.realpath(os.path.abspath(path))
        try:
            if not stat.S_ISREG(os.stat(real).st_mode) and not stat.S_ISDIR(os.stat(real).st_mode):
                continue
        except (OSError, ValueError):
            pass
        if real in seen:
            raise ArlkitError(f"{seen[real]} and {flag} both write {path!r}: two outputs cannot share one file; "
                              f"give each its own path")
        seen[real] = flag


def _prepare(args):
    """(registry, env config, problem, agent config, task, warnings), all input checked: each
    spec parsed once, and the agent's tree resolved once for the task (its ``auto`` beliefs),
    the tree that the run builds its agent from and that ``--json``'s ``config`` shows."""
    from arlkit import make_problem
    from arlkit.agents.base import resolve_for_task
    from arlkit.registry import get_registry
    from arlkit.resolved import no_effect_warnings

    reg = get_registry()
    env_config = reg.config("environment", args.env)
    problem = make_problem(env_config, episodes=args.episodes, steps=args.steps, cost=args.cost)
    agent_config = reg.config("agent", args.agent)
    task = problem.task()
    warnings = no_effect_warnings(agent_config, problem, cost_given=args.cost is not None, task=task)
    return reg, env_config, problem, resolve_for_task(agent_config, task, reg), task, warnings


def _searches(agent_config) -> bool:
    return hasattr(agent_config, "max_nodes")


def _stopped_text(steps: list[int], total: int, max_nodes) -> str:
    shown_steps = ", ".join(map(str, steps[:10])) + (", ..." if len(steps) > 10 else "")
    return (f"the search stopped early at the node bound max_nodes={max_nodes:,} in {len(steps)} of {total} steps "
            f"(steps {shown_steps}): those decisions rest on fewer simulations than sims asks")


def cmd_run(args) -> int:
    if args.workers != 1 and args.seeds is None:
        raise ArlkitError("--workers runs seeds in parallel: give --seeds as well (e.g. --seeds 0-9)")
    if args.seeds is not None:
        return _run_many(args)
    from arlkit.registry import build_component
    from arlkit.resolved import run_config
    from arlkit.runner import run

    seed = 0 if args.seed is None else args.seed
    reg, env_config, problem, agent_config, task, warnings = _prepare(args)
    observer_configs = [reg.config("observer", spec) for spec in args.observer]
    outputs = [(f"--observer {spec}", getattr(c, "path", None)) for spec, c in zip(args.observer, observer_configs)]
    if args.record:
        outputs.append(("--record", args.record))
    check_distinct_outputs(outputs)
    if args.save_tree and not _searches(agent_config):  # refused before any observer opens a file
        raise ArlkitError(f"--save-tree saves a search planner's trees (bamcp, bamcp++, ...); agent "
                          f"{args.agent!r} builds none")
    observers = []
    try:  # an observer that failed to build discards the files the ones before it opened
        for config in observer_configs:
            observers.append(build_component(config, registry=reg))
        if args.record:
            observers.append(record_observer(reg, args.record, args.tree_every))
    except BaseException:
        for ob in observers:
            abort = getattr(ob, "on_run_abort", None)  # a plugin's observer need not subclass Observer
            if callable(abort):
                abort()
        raise
    saver = None
    if args.save_tree:
        from arlkit.search.treefile import TreeSaver

        saver = TreeSaver(args.save_tree, {"env": args.env, "agent": args.agent, "seed": seed})
        observers.append(saver)
    limits = SearchLimits() if _searches(agent_config) else None
    if limits is not None:
        observers.append(limits)
    for line in warnings:
        print(f"arlkit: warning: {line}", file=sys.stderr)
    progress = None
    bar = None
    if not args.json and not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=problem.horizon, unit="step", file=sys.stderr, leave=False)
        progress = lambda done, total: bar.update(1)  # noqa: E731
    try:
        result = run(problem, agent_config, seed=seed, agent_name=args.agent, observers=observers,
                     progress=progress, observer_errors=args.observer_errors)
    finally:
        if bar is not None:
            bar.close()
    out = result.to_dict(per_step=args.per_step)
    out["env"] = args.env
    if limits is not None:
        out["stopped_early_steps"] = len(limits.stopped_steps)
        out["max_nodes"] = int(agent_config.max_nodes)
    if warnings:
        out["warnings"] = warnings
    if saver is not None:
        out["saved_trees"] = {"dir": args.save_tree, "count": len(saver.saved)}
    out["config"] = run_config(env_config, agent_config, problem, reg, task=task)
    if args.json:
        print(finite_json(out), file=result_stream())
        return 0
    if not all_finite([result.total_return, result.earned]):
        raise ArlkitError("the run's return is not a finite number (inf or nan); nothing was printed")
    print(f"env {args.env}  agent {args.agent}  seed {seed}")
    print(f"return {result.total_return:.4g}  (earned {result.earned:.4g}, {result.queries} "
          f"quer{'y' if result.queries == 1 else 'ies'} at c={result.query_cost:g})  steps {result.steps}  "
          f"wall {result.wall_s:.3f}s")
    if limits is not None and limits.stopped_steps:
        print(_stopped_text(limits.stopped_steps, result.steps, agent_config.max_nodes))
    for _, path in outputs:
        if isinstance(path, str) and path:
            print(f"recording written to {path}  (open it with: arlkit view {shlex.quote(path)})")
    if saver is not None:
        print(f"{len(saver.saved)} search trees saved in {args.save_tree}/  (step-NNNNNN.npz and .json; "
              f"to Rerun with: arlkit view-tree {args.save_tree} --out trees.rrd)")
    return 0


# --- many seeds ------------------------------------------------------------------------------
def run_seed(job) -> dict:
    """One seed's run (here or in a worker process): its row. ``job`` is ``(env config,
    episodes, steps, cost, agent config, agent label, seed)``, the configs already parsed."""
    from arlkit import make_problem
    from arlkit.runner import run

    env_config, episodes, steps, cost, config, agent, seed = job
    problem = make_problem(env_config, episodes=episodes, steps=steps, cost=cost)
    limits = SearchLimits() if _searches(config) else None
    # A worker's stdout is the command's: a plugin's print there must not reach the results.
    with contextlib.redirect_stdout(sys.stderr):
        result = run(problem, config, seed=seed, agent_name=agent, observers=[limits] if limits else ())
    row = {"seed": int(seed), "return": float(result.total_return), "earned": float(result.earned),
           "queries": int(result.queries), "steps": int(result.steps), "wall_s": round(float(result.wall_s), 4)}
    if limits is not None:
        row["stopped_early_steps"] = len(limits.stopped_steps)
    return row


def seed_summary(rows: list[dict]) -> dict:
    """Mean, SD (n - 1), SE, min and max of the return over the rows, and the queries' mean
    and SD (SD and SE are ``None`` for a single run)."""
    ret = np.array([r["return"] for r in rows], dtype=np.float64)
    q = np.array([r["queries"] for r in rows], dtype=np.float64)
    n = len(rows)
    sd = float(ret.std(ddof=1)) if n > 1 else None
    out = {"runs": n, "mean": float(ret.mean()), "sd": sd, "se": None if sd is None else sd / math.sqrt(n),
           "min": float(ret.min()), "max": float(ret.max()), "queries_mean": float(q.mean()),
           "queries_sd": float(q.std(ddof=1)) if n > 1 else None,
           "steps": int(rows[0]["steps"]) if len({r["steps"] for r in rows}) == 1 else None}
    if any("stopped_early_steps" in r for r in rows):
        out["stopped_early_steps"] = int(sum(r.get("stopped_early_steps", 0) for r in rows))
    return out


def seeds_text(seeds: list[int]) -> str:
    if len(seeds) > 1 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ",".join(map(str, seeds))


def _num(x, fmt=".4g") -> str:
    return "n/a" if x is None else format(x, fmt)


def _run_many(args) -> int:
    from arlkit.resolved import run_config

    if args.record:
        raise ArlkitError("--record records one run: give --seed S instead of --seeds (or record each seed "
                          "with its own --seed)")
    if args.observer:
        raise ArlkitError("--observer watches one run: give --seed S instead of --seeds")
    if args.per_step:
        raise ArlkitError("--per-step prints one run's arrays: give --seed S instead of --seeds")
    if args.save_tree:
        raise ArlkitError("--save-tree saves one run's trees: give --seed S instead of --seeds")
    reg, env_config, problem, agent_config, task, warnings = _prepare(args)  # bad input fails here, before any run
    for line in warnings:
        print(f"arlkit: warning: {line}", file=sys.stderr)
    # Each job carries the parsed, resolved configs (a worker process unpickles them): no seed
    # parses a spec again.
    jobs = [(env_config, args.episodes, args.steps, args.cost, agent_config, args.agent, s) for s in args.seeds]
    bar = None
    progress = None
    if not args.json and not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="run", file=sys.stderr, leave=False)
        progress = bar.update
    started = time.perf_counter()
    try:
        rows = map_jobs(run_seed, jobs, int(args.workers), progress)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - started
    summary = seed_summary(rows)
    if not all_finite([summary["mean"], summary["min"], summary["max"]]):
        raise ArlkitError("a run's return is not a finite number (inf or nan); nothing was printed")
    if args.json:
        out = {"env": args.env, "agent": args.agent, "seeds": list(args.seeds), "workers": int(args.workers),
               "summary": summary, "rows": rows, "wall_s": round(wall, 4)}
        if _searches(agent_config):
            out["max_nodes"] = int(agent_config.max_nodes)
        if warnings:
            out["warnings"] = warnings
        out["config"] = run_config(env_config, agent_config, problem, reg, task=task)
        print(finite_json(out), file=result_stream())
        return 0
    print(f"env {args.env}  agent {args.agent}  seeds {seeds_text(list(args.seeds))} ({len(rows)} "
          f"run{'s' if len(rows) != 1 else ''})")
    print(f"{'seed':>6} {'return':>9} {'earned':>9} {'queries':>8} {'steps':>7}")
    for r in rows:
        print(f"{r['seed']:>6} {r['return']:>9.4g} {r['earned']:>9.4g} {r['queries']:>8} {r['steps']:>7}")
    print(f"return mean {summary['mean']:.4g}  SD {_num(summary['sd'])}  SE {_num(summary['se'])}  "
          f"min {summary['min']:.4g}  max {summary['max']:.4g}  ({len(rows)} runs)")
    print(f"queries mean {summary['queries_mean']:.4g}  SD {_num(summary['queries_sd'])}  wall {wall:.3f}s "
          f"({args.workers} worker{'s' if args.workers != 1 else ''})")
    if summary.get("stopped_early_steps"):
        print(f"the search stopped early at the node bound max_nodes={agent_config.max_nodes:,} in "
              f"{summary['stopped_early_steps']} steps over all runs: those decisions rest on fewer simulations "
              "than sims asks")
    return 0
