"""What the command modules share: the argparse ``type`` converters that give one readable
line for bad input (:func:`bounded`, :func:`parse_seeds`, ...), the horizon flags every
command that runs an environment takes, the JSON that refuses a non-finite number, and the
stream a command prints its result to."""

from __future__ import annotations

import argparse
import contextlib
import json
import re
import sys

from arlkit.errors import ArlkitError
from arlkit.limits import MAX_RUNS, MAX_WORKERS
from arlkit.params import shown

__all__ = ["bounded", "output_path", "parse_seeds", "MAX_SEEDS", "load_problem_from_args", "add_horizon_args",
           "parse_label", "AgentListAction", "workers_arg", "runs_arg", "finite_json", "all_finite",
           "result_stream", "results_on_stdout_only"]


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
    """The environment of ``--env`` with ``--episodes``/``--steps`` and ``--cost``
    (:func:`arlkit.make_problem`)."""
    from arlkit import make_problem

    return make_problem(env_spec, episodes=episodes, steps=steps, cost=cost)


def finite_json(out: dict) -> str:
    """``out`` as JSON, refusing (one line) a non-finite number, which JSON cannot hold."""
    try:
        return json.dumps(out, allow_nan=False)
    except ValueError:
        bad = [k for k, v in out.items() if not all_finite(v)]
        raise ArlkitError(f"the run's {', '.join(bad) or 'result'} is not a finite number (inf or nan), which "
                          "JSON cannot hold; nothing was printed") from None


def all_finite(value) -> bool:
    import math

    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, (list, tuple)):
        return all(all_finite(v) for v in value)
    if isinstance(value, dict):
        return all(all_finite(v) for v in value.values())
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


#: Where a ``--json`` command prints its result: the real stdout, saved while everything
#: else printed to stdout (a plugin's ``print`` while it loads or runs) goes to stderr.
_result_stream = None


def result_stream():
    """The stream a command prints its result to: stdout, also while
    :func:`results_on_stdout_only` sends other printing to stderr for a ``--json`` command
    (so its stdout is exactly the JSON)."""
    return _result_stream if _result_stream is not None else sys.stdout


@contextlib.contextmanager
def results_on_stdout_only():
    """While a ``--json`` command runs: :func:`result_stream` is the real stdout and every
    other print to stdout goes to stderr."""
    global _result_stream
    _result_stream = sys.stdout
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        _result_stream = None
