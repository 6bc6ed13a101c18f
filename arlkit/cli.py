"""The ``arlkit`` command line. Bad input exits 2 with one line on stderr; Ctrl-C exits 130
with one line; an output that cannot be written (a full disk) exits 1 with one line."""

from __future__ import annotations

import argparse
import errno
import gc
import json
import os
import sys
from typing import Callable

from arlkit.errors import ArlkitError
from arlkit.params import shown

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
        out["warnings"] = list(reg.warnings)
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
    for line in reg.warnings:
        print(f"warning: {line}")
    return 0


def load_problem_from_args(env_spec: str, episodes=None, steps=None, cost=None):
    from arlkit.registry import build_component, get_registry

    reg = get_registry()
    env_config = reg.config("environment", env_spec)
    problem = build_component(env_config, registry=reg)
    if episodes is not None or steps is not None or cost is not None:
        problem = problem.with_horizon(episodes=episodes, steps=steps, query_cost=cost)
    return problem


def _finite_json(out: dict) -> str:
    """``out`` as JSON, refusing (one line) a non-finite number, which JSON cannot hold."""
    try:
        return json.dumps(out, allow_nan=False)
    except ValueError:
        bad = [k for k, v in out.items() if not _all_finite(v)]
        raise ArlkitError(f"the run's {', '.join(bad) or 'result'} is not a finite number (inf or nan), which "
                          "JSON cannot hold; nothing was printed") from None


def _all_finite(value) -> bool:
    import math

    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, (list, tuple)):
        return all(_all_finite(v) for v in value)
    if isinstance(value, dict):
        return all(_all_finite(v) for v in value.values())
    return True


def _cmd_run(args) -> int:
    from arlkit.registry import build_component, get_registry
    from arlkit.runner import run

    reg = get_registry()
    problem = load_problem_from_args(args.env, args.episodes, args.steps, args.cost)
    agent_config = reg.config("agent", args.agent)
    observers = [build_component(reg.config("observer", spec), registry=reg) for spec in args.observer]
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
        print(_finite_json(out))
    else:
        if not _all_finite([result.total_return, result.earned]):
            raise ArlkitError("the run's return is not a finite number (inf or nan); nothing was printed")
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
    p.add_argument("--record", metavar="FILE.rrd", type=_output_path, help="write a Rerun recording of the run")
    p.add_argument("--tree-every", type=bounded(int, ge=0), default=None,
                   help="with --record: also log the tree every K simulations (0: once per step)")
    p.add_argument("--observer", action="append", default=[], metavar="SPEC",
                   help="attach an observer component by spec (repeatable), e.g. rerun:path=run.rrd")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _output_path(text: str) -> str:
    """An argparse ``type`` for a file to write: not empty (``--record ""`` would record nothing)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("needs a file name, got an empty one")
    return text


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
        except ValueError:  # also a number beyond Python's 4300-digit limit for int()
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {shown(text)}") from None
        if (kind is float and not math.isfinite(value)) or (ge is not None and value < ge) or (
                le is not None and value > le):
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {shown(text)}")
        return value

    return convert


COMMANDS["plugins"] = (_add_plugins, _cmd_plugins, "list every registered component by kind")
COMMANDS["run"] = (_add_run, _cmd_run, "run one agent on one environment")


def _load_extra_commands():
    # Commands that live with the part of the system they drive.
    import importlib

    for module in ("arlkit.bench", "arlkit.demo", "arlkit.exact.cli", "arlkit.experiments.cli", "arlkit_viewer.cli"):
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


def _silence_stdout():
    """Point stdout at /dev/null, so that the interpreter's last flush at exit does not fail
    a second time (and print a traceback) on output that could not be written."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is no file (captured in a test): nothing to flush
        pass


def main(argv=None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        code = COMMANDS[args.command][1](args) or 0
        sys.stdout.flush()  # a full disk shows here, inside the handlers below
        return code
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
        _silence_stdout()
        return 1
    except OSError as err:  # the system's refusal, e.g. stdout on a full disk (ENOSPC): one line
        if err.filename is None and err.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO):
            print(f"arlkit: error: cannot write the output: {err.strerror}", file=sys.stderr)
        else:
            where = f": {err.filename!r}" if err.filename is not None else ""
            print(f"arlkit: error: {err.strerror or err}{where}", file=sys.stderr)
        _silence_stdout()
        return 1


if __name__ == "__main__":
    # Commands register themselves in the imported module ``arlkit.cli``, not in ``__main__``.
    from arlkit.cli import main as _main

    sys.exit(_main())
