"""The ``arlkit`` command line. Bad input exits 2 with one line on stderr; Ctrl-C or SIGTERM
exits 130 with one line; stdout that cannot be written (closed, a full disk, a closed pipe)
exits 1, the same for every command and ``--help`` (one line, except for a closed pipe such
as ``| head``, which ends quietly)."""

from __future__ import annotations

import argparse
import errno
import gc
import json
import os
import re
import sys

from arlkit.errors import ArlkitError
from arlkit.limits import MAX_RUNS, MAX_WORKERS
from arlkit.params import shown

__all__ = ["main", "build_parser", "bounded", "output_path", "parse_seeds", "load_problem_from_args",
           "add_horizon_args", "parse_label", "AgentListAction", "workers_arg", "runs_arg", "result_stream"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one readable line, exit 2, no usage dump
        raise _UsageError(f"{self.prog}: {message}")

    def _print_message(self, message, file=None):
        # argparse drops a failed write (--help > /dev/full would exit 0): let it reach main
        if message:
            (file or sys.stderr).write(message)


class _UsageError(Exception):
    pass


#: A label: what a table row and an entity path can show (letters, digits and ``_ . + -``).
_LABEL = re.compile(r"[A-Za-z0-9_.+-]+")


def parse_label(text: str) -> tuple[str, str]:
    """``NAME=SPEC`` as ``(NAME, SPEC)``: an argparse ``type`` for ``--label``."""
    name, eq, spec = text.partition("=")
    name, spec = name.strip(), spec.strip()
    if not eq or ":" in name or not spec:
        raise argparse.ArgumentTypeError(f"must be NAME=SPEC (e.g. mine=bamcp++:selection=minmax), got {text!r}")
    if not _LABEL.fullmatch(name):
        raise argparse.ArgumentTypeError(f"the name {name!r} may hold only letters, digits and _ . + -")
    return name, spec


class AgentListAction(argparse.Action):
    """``--agent SPEC`` and ``--label NAME=SPEC`` into one list of ``(label, spec)``, in the
    order given (the first is the one the others are paired against)."""

    def __call__(self, parser, namespace, value, option_string=None):
        agents = list(getattr(namespace, self.dest, None) or [])
        agents.append(value if isinstance(value, tuple) else (value, value))
        setattr(namespace, self.dest, agents)


def add_horizon_args(p, episodes_help: str = "number of episodes"):
    """``--episodes`` or ``--steps`` (one of them) and ``--cost``: how every command that runs
    an environment changes its horizon and query cost (read back by :func:`load_problem_from_args`)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--episodes", type=bounded(int, ge=1), help=episodes_help)
    g.add_argument("--steps", type=bounded(int, ge=1), help="number of steps (continuing tasks)")
    p.add_argument("--cost", type=bounded(float, ge=0), help="query cost c (default: the environment's, 0.5)")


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


def output_path(text: str) -> str:
    """An argparse ``type`` for a file to write: not empty (``--record ""`` would record nothing)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("needs a file name, got an empty one")
    return text


#: At most this many seeds in one ``--seeds`` (each seed is a whole run): arlkit.limits.MAX_RUNS.
MAX_SEEDS = MAX_RUNS


def parse_seeds(text: str) -> list[int]:
    """An argparse ``type`` for ``--seeds``: ``A-B`` (seeds A to B inclusive), ``N`` (a
    count: seeds 0 to N-1) or a comma list ``3,5,8``."""
    raw = text.strip()
    allowed = "a range A-B (e.g. 0-9), a count N (seeds 0..N-1) or a list such as 3,5,8"
    if not raw.isascii():  # int() reads full-width digits
        raise argparse.ArgumentTypeError(f"must be {allowed}, got {shown(text)}")
    try:
        if "," in raw:
            seeds = [int(t) for t in raw.split(",")]
        elif "-" in raw.lstrip("-"):
            lo, hi = raw.split("-", 1)
            lo, hi = int(lo), int(hi)
            if hi < lo:
                raise argparse.ArgumentTypeError(f"the range {shown(text)} is empty: write A-B with A <= B")
            if hi - lo + 1 > MAX_SEEDS:
                raise argparse.ArgumentTypeError(f"at most {MAX_SEEDS:,} seeds (each is a run), got {hi - lo + 1:,}")
            seeds = list(range(lo, hi + 1))
        else:
            n = int(raw)
            if n < 1:
                raise argparse.ArgumentTypeError(f"a count must be >= 1, got {shown(text)}")
            if n > MAX_SEEDS:
                raise argparse.ArgumentTypeError(f"at most {MAX_SEEDS:,} seeds (each is a run), got {n:,}")
            seeds = list(range(n))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {allowed}, got {shown(text)}") from None
    if any(s < 0 for s in seeds):
        raise argparse.ArgumentTypeError(f"seeds must be >= 0, got {shown(text)}")
    if len(seeds) > MAX_SEEDS:
        raise argparse.ArgumentTypeError(f"at most {MAX_SEEDS:,} seeds (each is a run), got {len(seeds):,}")
    if len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"a seed is listed twice in {shown(text)}")
    return seeds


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
            if not text.isascii():  # int() and float() read full-width digits ("１０")
                raise ValueError
            value = kind(text)
        except ValueError:  # also a number beyond Python's 4300-digit limit for int()
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {shown(text)}") from None
        if (kind is float and not math.isfinite(value)) or (ge is not None and value < ge) or (
                le is not None and value > le):
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {shown(text)}")
        return value

    return convert


def workers_arg(text: str) -> int:
    """An argparse ``type`` for ``--workers``: 1 to :data:`arlkit.limits.MAX_WORKERS`."""
    return bounded(int, ge=1, le=MAX_WORKERS)(text)


def runs_arg(text: str) -> int:
    """An argparse ``type`` for a number of runs (``--draws``, ``demo --seeds``): 1 to
    :data:`arlkit.limits.MAX_RUNS`."""
    return bounded(int, ge=1, le=MAX_RUNS)(text)


def build_parser(registry=None) -> argparse.ArgumentParser:
    """The parser of every subcommand the plugins register (``register_commands`` hook)."""
    from arlkit.registry import get_registry

    registry = registry or get_registry()
    parser = _Parser(prog="arlkit", description="Planning for Active Reinforcement Learning.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, command in registry.commands().items():
        try:  # on a scratch parser first: a plugin's broken command must not take the others down
            command.add_arguments(_Parser(prog=f"arlkit {name}"))
        except KeyboardInterrupt:
            raise
        except Exception as err:
            from arlkit.registry import _reason

            print(f"arlkit: command {name!r} (plugin {command.plugin!r}) failed to set up its arguments and was "
                  f"skipped: {_reason(err)}", file=sys.stderr)
            continue
        p = sub.add_parser(name, help=command.help, description=command.help)
        p.set_defaults(_command=command)
        command.add_arguments(p)
    return parser


#: Where a ``--json`` command prints its result: the real stdout, saved while everything
#: else printed to stdout (a plugin's ``print`` while it loads or runs) goes to stderr.
_result_stream = None


def result_stream():
    """The stream a command prints its result to: stdout, also while :func:`_handle` sends
    other printing to stderr for a ``--json`` command (so its stdout is exactly the JSON)."""
    return _result_stream if _result_stream is not None else sys.stdout


def _handle(command, args) -> int:
    """Run ``command``; a third-party handler's unexpected exception is one line naming it
    (a built-in's is a bug, and keeps its traceback)."""
    from arlkit.registry import BUILTIN_DISTRIBUTION, _reason, get_registry

    global _result_stream
    try:
        if getattr(args, "json", False) is True:
            import contextlib

            _result_stream = sys.stdout
            with contextlib.redirect_stdout(sys.stderr):
                return command.handler(args) or 0
        return command.handler(args) or 0
    except (ArlkitError, KeyboardInterrupt, OSError, _UsageError):
        raise
    except Exception as err:
        dist = dict(get_registry().plugins).get(command.plugin)
        if dist == BUILTIN_DISTRIBUTION:
            raise
        raise ArlkitError(f"command {command.name!r} (plugin {command.plugin!r}) failed: {_reason(err)}") from err
    finally:
        _result_stream = None


def _silence_stdout():
    """Point stdout at /dev/null, so that the interpreter's last flush at exit does not fail
    a second time (and print a traceback) on output that could not be written."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is no file (captured in a test): nothing to flush
        pass


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    """The ``arlkit`` command. SIGTERM (``kill``, a batch scheduler) stops every command as
    Ctrl-C does: "arlkit: interrupted", exit 130, child processes stopped."""
    import signal

    try:
        previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    except ValueError:  # not the main thread: leave signals alone
        previous = None
    try:
        return _main(argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _interrupted() -> int:
    # Interpreter shutdown would then walk numba's many objects (0.5 s or more on a busy
    # machine); frozen, they are skipped and Ctrl-C ends the command at once.
    gc.freeze()
    print("arlkit: interrupted", file=sys.stderr)
    return 130


def _caused_by_interrupt(err: BaseException) -> bool:
    seen = 0
    while err is not None and seen < 20:
        if isinstance(err, KeyboardInterrupt):
            return True
        err = err.__cause__ or err.__context__
        seen += 1
    return False


def _stdout_closed() -> bool:
    """Whether there is no stdout to print to (``arlkit ... >&-``)."""
    if sys.stdout is None:
        return True
    import io

    try:
        os.fstat(sys.stdout.fileno())
    except io.UnsupportedOperation:  # a stdout with no file behind it (captured in a test): usable
        return False
    except (OSError, ValueError):  # fd 1 closed, or sys.stdout itself closed
        return True
    return False


def _main(argv=None) -> int:
    if _stdout_closed():
        # The one rule for every command and --help: output that cannot be written exits 1.
        print("arlkit: error: cannot write the output: stdout is closed", file=sys.stderr)
        return 1
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit:  # --help, --version: their text must reach stdout, or the rule below holds
            sys.stdout.flush()
            raise
        if args.command is None:
            parser.print_help()
            return 2
        code = _handle(args._command, args)
        sys.stdout.flush()  # a full disk shows here, inside the handlers below
        return code
    except _UsageError as err:
        print(str(err), file=sys.stderr)
        return 2
    except ArlkitError as err:
        print(f"arlkit: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return _interrupted()
    except SystemError as err:
        # A signal that arrives while numba's compiled code hands back a result surfaces as
        # "returned a result with an exception set", the KeyboardInterrupt as its context.
        if _caused_by_interrupt(err):
            return _interrupted()
        raise
    except MemoryError:  # an allocation within arlkit's bounds that the machine (or a ulimit) refused
        gc.collect()
        print("arlkit: error: out of memory (the system refused an allocation; ask for fewer simulations, "
              "states or runs, or raise the memory limit)", file=sys.stderr)
        return 2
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


if __name__ == "__main__":  # python -m arlkit.cli: run the one arlkit.cli the commands import (result_stream)
    from arlkit.cli import main as _main_of_the_module

    sys.exit(_main_of_the_module())
