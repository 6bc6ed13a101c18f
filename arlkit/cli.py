"""The ``arlkit`` command line. Bad input exits 2 with one line on stderr."""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
from typing import Callable

from arlkit.errors import ArlkitError

__all__ = ["main", "build_parser", "bounded", "COMMANDS"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one readable line, exit 2, no usage dump
        raise _UsageError(f"{self.prog}: {message}")


class _UsageError(Exception):
    pass


def _cmd_plugins(args) -> int:
    from arlkit.registry import KINDS, get_registry

    reg = get_registry()
    if args.json:
        out = {kind: {name: {"plugin": c.plugin, "summary": c.summary,
                             "parameters": [dict(zip(("key", "default", "allowed", "help"), p))
                                            for p in c.parameters()]}
                      for name, c in sorted(reg.components(kind).items())} for kind in KINDS}
        out["errors"] = [{"plugin": p, "error": e} for p, e in reg.errors]
        print(json.dumps(out, indent=2))
        return 0
    for kind in KINDS:
        comps = reg.components(kind)
        if not comps:
            continue
        print(f"{kind}s:")
        for name, c in sorted(comps.items()):
            print(f"  {name}  [plugin: {c.plugin}]  {c.summary}")
            for key, default, allowed, help_ in c.parameters():
                print(f"      {key}={default}  ({allowed})  {help_}")
            for slot in getattr(c.config, "part_slots", ()):
                print(f"      {slot.key}={slot.default}  ({slot.kind} part)  {slot.help}")
    for name, err in reg.errors:
        print(f"failed plugin: {name}: {err}")
    return 0


def load_problem_from_args(env_spec: str, episodes=None, steps=None, cost=None):
    from arlkit.registry import get_registry

    reg = get_registry()
    env_config = reg.config("environment", env_spec)
    problem = env_config.build()
    if episodes is not None or steps is not None or cost is not None:
        problem = problem.with_horizon(episodes=episodes, steps=steps, query_cost=cost)
    return problem


def _cmd_run(args) -> int:
    from arlkit.registry import get_registry
    from arlkit.runner import run

    reg = get_registry()
    problem = load_problem_from_args(args.env, args.episodes, args.steps, args.cost)
    agent_config = reg.config("agent", args.agent)
    observers = [reg.config("observer", spec).build() for spec in args.observer]
    if args.record:
        from arlkit_viewer.recorder import RerunRecorder  # optional part, issue 5

        observers.append(RerunRecorder(args.record, **({"tree_every": args.tree_every}
                                                          if args.tree_every is not None else {})))
    progress = None
    bar = None
    if not args.json and not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=problem.horizon, unit="step", file=sys.stderr, leave=False)
        progress = lambda done, total: bar.update(1)  # noqa: E731
    try:
        result = run(problem, agent_config, seed=args.seed, agent_name=args.agent, observers=observers,
                     progress=progress)
    finally:
        if bar is not None:
            bar.close()
    out = result.to_dict(per_step=args.per_step)
    out["env"] = args.env
    if args.json:
        print(json.dumps(out))
    else:
        print(f"env {args.env}  agent {args.agent}  seed {args.seed}")
        print(f"return {result.total_return:.4g}  (earned {result.earned:.4g}, {result.queries} queries "
              f"at c={result.query_cost:g})  steps {result.steps}  wall {result.wall_s:.3f}s")
        if args.record:
            print(f"recording written to {args.record}  (open it with: arlkit view {args.record})")
    return 0


#: Subcommands: name -> (add-arguments function, handler). Other modules add to it.
COMMANDS: dict[str, tuple[Callable, Callable, str]] = {}


def _add_plugins(p):
    p.add_argument("--json", action="store_true", help="print JSON")


def _add_run(p):
    p.add_argument("--env", required=True, help="environment spec, e.g. late-fork:n=4")
    p.add_argument("--agent", required=True, help="agent spec, e.g. bamcp++:sims=20000")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--episodes", type=bounded(int, ge=1), help="number of episodes")
    g.add_argument("--steps", type=bounded(int, ge=1), help="number of steps (continuing tasks)")
    p.add_argument("--cost", type=bounded(float, ge=0), help="query cost c (default: the environment's, 0.5)")
    p.add_argument("--seed", type=bounded(int, ge=0), default=0, help="run seed (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--per-step", action="store_true", help="with --json: include per-step arrays")
    p.add_argument("--record", metavar="FILE.rrd", help="write a Rerun recording of the run")
    p.add_argument("--tree-every", type=bounded(int, ge=0), default=None,
                   help="with --record: also log the tree every K simulations (0: once per step)")
    p.add_argument("--observer", action="append", default=[], metavar="SPEC",
                   help="attach an observer component by spec (repeatable), e.g. rerun:path=run.rrd")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def bounded(kind=int, *, ge=None, le=None):
    """An argparse ``type``: parse ``kind`` and require ``ge <= value <= le``; a bad value
    gives one line that states the allowed range (argparse adds the flag's name)."""
    import math

    noun = "an integer" if kind is int else "a number"
    if ge is not None and le is not None:
        allowed = f"{noun} {ge}..{le}"
    elif ge is not None:
        allowed = f"{noun} >= {ge}"
    else:
        allowed = noun

    def convert(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}") from None
        if (kind is float and not math.isfinite(value)) or (ge is not None and value < ge) or (
                le is not None and value > le):
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}")
        return value

    return convert


COMMANDS["plugins"] = (_add_plugins, _cmd_plugins, "list every registered component by kind")
COMMANDS["run"] = (_add_run, _cmd_run, "run one agent on one environment")


def _load_extra_commands():
    # Commands that live with the part of the system they drive.
    import importlib

    for module in ("arlkit.bench", "arlkit.demo", "arlkit.experiments.cli", "arlkit_viewer.cli"):
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as err:
            if err.name not in (module, module.rsplit(".", 1)[0]):
                raise


def build_parser() -> argparse.ArgumentParser:
    _load_extra_commands()
    parser = _Parser(prog="arlkit", description="Planning for Active Reinforcement Learning.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (add, _, help_) in COMMANDS.items():
        add(sub.add_parser(name, help=help_, description=help_))
    return parser


def main(argv=None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        return COMMANDS[args.command][1](args) or 0
    except _UsageError as err:
        print(str(err), file=sys.stderr)
        return 2
    except ArlkitError as err:
        print(f"arlkit: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # Interpreter shutdown would then walk numba's many objects (0.5 s or more on a busy
        # machine); frozen, they are skipped and Ctrl-C ends the command at once.
        gc.freeze()
        print("arlkit: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    # Commands register themselves in the imported module ``arlkit.cli``, not in ``__main__``.
    from arlkit.cli import main as _main

    sys.exit(_main())
