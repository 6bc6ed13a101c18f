"""``arlkit reproduce``, ``arlkit report``, ``arlkit experiment`` and ``arlkit tune``."""

from __future__ import annotations

import argparse
import errno
import functools
import shlex
import sys
import tomllib

from arlkit.cli.common import workers_arg
from arlkit.errors import ArlkitError, ConfigError

__all__ = ["COMMANDS"]


def _var_override(text: str):
    """``--set KEY=VALUE``: the value is read as TOML (``5``, ``0.5``, ``[10, 20]``), or
    kept as a string when it is not TOML (``--set agent=bamcp``)."""
    key, eq, raw = text.partition("=")
    key = key.strip()
    if not eq or not key:
        raise argparse.ArgumentTypeError(f"must be KEY=VALUE (a variable of the experiment), got {text!r}")
    if "\n" in raw or "\r" in raw:
        raise argparse.ArgumentTypeError(f"{key}: a value must be on one line")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    except (ValueError, RecursionError) as err:  # e.g. an integer of thousands of digits
        from arlkit.experiments.spec import too_many_digits

        reason = too_many_digits(err) if isinstance(err, ValueError) else "nested too deeply"
        raise argparse.ArgumentTypeError(f"{key}: {reason}") from None
    return key, value


def _one_line_errors(handler):
    """Turn the ways the file system can refuse (a read-only folder, a full disk, a path
    that is a file) into one line, naming the file, instead of a traceback."""
    @functools.wraps(handler)
    def run(*args, **kwargs):
        from arlkit.experiments.files import one_line, os_error

        try:
            return handler(*args, **kwargs)
        except ArlkitError as err:  # a value quoted from a file may hold a line break
            err.args = (one_line(str(err)),)
            raise
        except BrokenPipeError:  # stdout closed (| head): the CLI ends quietly
            raise
        except OSError as err:
            if err.filename is None and err.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO):
                raise  # stdout on a full disk: the CLI's one rule (exit 1) for output that cannot be written
            target = err.filename or "a file"
            raise os_error(err, f"use {target}") from None
        except RecursionError:
            raise ArlkitError("an input is nested too deeply") from None
        except MemoryError:
            raise ArlkitError("out of memory") from None

    return run


def _names(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("give a comma-separated list of names")
    return names


def _add_run_options(p):
    p.add_argument("--budget", default=None,
                   help="smoke (seconds), small (a laptop, well under an hour), paper (the paper's setting); "
                        "default small (paper if the file defines no small budget)")
    p.add_argument("--out", help="results directory (default results/EXPERIMENT/BUDGET)")
    p.add_argument("--workers", type=workers_arg, default=1,
                   help="parallel runs (local processes, or the CPUs of a local Ray); default 1")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local processes (default) or Ray (connects to RAY_ADDRESS or starts a local Ray)")
    p.add_argument("--agents", type=_names, help="run only these agents (comma-separated labels)")
    p.add_argument("--groups", type=_names, help="run only these groups (rows/panels; comma-separated)")
    p.add_argument("--set", dest="overrides", type=_var_override, action="append", default=[], metavar="VAR=VALUE",
                   help="override an experiment variable, e.g. --set sims=5000 (repeatable)")
    p.add_argument("--tuned", help="tuned-hyperparameter file (default: the tune experiment's tuned.json)")
    p.add_argument("--fresh", action="store_true",
                   help="set aside runs.jsonl, experiment.json and the report's files (to *.old) and start over")
    p.add_argument("--allow-code-change", action="store_true",
                   help="resume even though the finished runs came from another version of the code or plugins")
    p.add_argument("--dry-run", action="store_true", help="print the plan (runs, done, pending) and stop")
    p.add_argument("--no-report", action="store_true", help="only run; write no report")
    p.add_argument("--no-plots", action="store_true", help="no PNG figures")
    p.add_argument("--no-rerun", action="store_true", help="no recording (the viewer's Rerun .rrd, or any other "
                                                             "report recorder's)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _add_reproduce(p):
    p.add_argument("experiment", help="a shipped experiment (fig3, table1, ...; see 'arlkit experiment list') "
                                      "or the path of an experiment .toml file")
    _add_run_options(p)


def _print_report(rep, stream=None):
    stream = stream or sys.stdout
    print(f"report: {rep['markdown']}", file=stream)
    for p in rep.get("pngs", []):
        print(f"figure: {p}", file=stream)
    for name, path in rep.get("recordings", {}).items():
        if name == "rerun":
            print(f"rerun:  {path}  (open with: rerun {path})", file=stream)
        else:
            print(f"recording ({name}): {path}", file=stream)
    if rep.get("tuned"):
        print(f"tuned:  {rep['tuned']}", file=stream)
    for n in rep.get("notes", []):
        print(f"note: {n}", file=stream)


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


@_one_line_errors
def _reproduce(args, experiment=None) -> int:
    import signal

    # SIGTERM (kill, a batch scheduler) stops a run as Ctrl-C does: workers are stopped and
    # every finished run is already on disk.
    try:
        previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    except ValueError:  # not the main thread
        previous = None
    try:
        return _reproduce_inner(args, experiment)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _reproduce_inner(args, experiment=None) -> int:
    from arlkit.experiments import reproduce

    name = experiment or args.experiment
    given = [key for key, _ in args.overrides]
    twice = sorted({key for key in given if given.count(key) > 1})
    if twice:
        raise ConfigError(f"--set {twice[0]} is given twice; give each variable once")
    summary = reproduce(
        name, budget=args.budget, out=args.out, workers=args.workers, executor=args.executor, agents=args.agents,
        groups=args.groups, overrides=dict(args.overrides), tuned=args.tuned, fresh=args.fresh,
        progress=False if args.quiet else None, report=not args.no_report, plots=not args.no_plots,
        rerun=not args.no_rerun, command="arlkit " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
        dry_run=args.dry_run, allow_code_change=args.allow_code_change)
    if args.dry_run:
        print(f"{summary['experiment']} budget {summary['budget']}: {summary['runs']} runs, "
              f"{summary['skipped']} already in {summary['out']}/runs.jsonl, {summary['pending']} to run")
        if summary.get("tuned_source"):
            print(f"tuned hyperparameters: {summary['tuned_source']}")
        return 0
    print(f"{summary['experiment']} budget {summary['budget']}: {summary['runs']} runs "
          f"({summary['skipped']} already done, {summary['ran']} run now) in {summary['wall_s']:.1f} s")
    if summary.get("tuned_source"):
        print(f"tuned hyperparameters: {summary['tuned_source']}")
    print(f"results: {summary['jsonl']}")
    if "report" in summary:
        _print_report(summary["report"])
    return 0


def _add_report(p):
    p.add_argument("results", help="a results directory (or its runs.jsonl)")
    p.add_argument("--out", help="where to write the report (default: the results directory)")
    p.add_argument("--no-plots", action="store_true", help="no PNG figures")
    p.add_argument("--no-rerun", action="store_true", help="no recording (the viewer's Rerun .rrd, or any other "
                                                             "report recorder's)")


@_one_line_errors
def _report(args) -> int:
    from arlkit.experiments import write_report

    rep = write_report(args.results, out=args.out, plots=not args.no_plots, rerun=not args.no_rerun)
    _print_report(rep)
    return 0


def _add_experiment(p):
    p.add_argument("action", choices=("list", "show"), help="list the shipped experiments, or show one's plan")
    p.add_argument("name", nargs="?", help="with show: an experiment name or .toml path")
    p.add_argument("--budget", default=None, help="with show: the budget to expand (default small, or paper if the "
                                                  "file defines no small budget, as for reproduce)")


@_one_line_errors
def _experiment(args) -> int:
    from arlkit.experiments import load_experiment, plan, shipped_experiments

    if args.action == "list":
        for name, path in shipped_experiments().items():
            exp = load_experiment(path)
            print(f"{name:8s} {exp.title}  [{exp.paper}]  budgets: {', '.join(exp.budget_names())}")
        return 0
    if not args.name:
        raise ConfigError("experiment show: give an experiment name, e.g. 'arlkit experiment show fig3'")
    exp = load_experiment(args.name)
    budget = args.budget or ("small" if "small" in exp.budgets else "paper")
    print(f"{exp.name}: {exp.title} [{exp.paper}]  file: {exp.source}")
    if exp.description:
        print(exp.description)
    print(f"reports: {', '.join(exp.reports)}  mode: {exp.mode}")
    v = exp.resolved_vars(budget)
    print(f"variables at budget {budget}: " + ", ".join(f"{k}={v[k]!r}" for k in v))
    try:
        cells = plan(exp, budget)
    except ConfigError as err:  # one line on stderr, exit 2, as every bad input
        raise ConfigError(f"cannot expand the plan: {err}") from None
    by = {}
    for c in cells:
        by.setdefault((c.group, c.agent), []).append(c)
    print(f"{len(cells)} runs:")
    for (g, a), cs in by.items():
        specs = sorted({c.agent_spec for c in cs})
        print(f"  {g} / {a}: {len(cs)} runs, env {cs[0].env_spec}, agent {specs[0]}"
              + (f" (+{len(specs) - 1} more settings)" if len(specs) > 1 else ""))
    return 0


def _add_tune(p):
    _add_run_options(p)


def _tune(args) -> int:
    return _reproduce(args, experiment="tune")


#: (name, add_arguments, handler, help) of each command; the built-in ``experiments`` plugin
#: registers them through the ``register_commands`` hook.
COMMANDS = [
    ("reproduce", _add_reproduce, _reproduce, "run (or resume) one of the paper's experiments and report it"),
    ("report", _add_report, _report, "write the Markdown table, PNG figures and Rerun recording of results"),
    ("experiment", _add_experiment, _experiment, "list the shipped experiment files or show one's runs"),
    ("tune", _add_tune, _tune, "the hyperparameter search (same as 'arlkit reproduce tune')"),
]
