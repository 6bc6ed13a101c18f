"""Upper bounds on what one command may ask for, checked before any work starts.

Each bound is far beyond what the paper or the docs use; it exists so that a typo (one zero
too many) ends in one line naming the estimate instead of a MemoryError after a minute, a
run that ignores Ctrl-C while the kernel allocates, or an ``Infinity`` in the results.

* :data:`MAX_STEPS` (10,000,000): real steps in one run. 10,000 times the paper's longest
  run (Double-Loop, 1,000 steps) and 100 times the docs' longest (100,000). The runner keeps
  25 bytes per step (250 MB at the bound) and a random agent needs about two minutes for it.
* :data:`MAX_ARRAY_BYTES` (128 MiB): the largest array a problem or an agent may allocate,
  e.g. the transition table ``[S, A, S]`` (16.7 million float64 entries: ``S = 2896`` with 2
  actions) or the optimal baseline's ``[horizon, S, A]`` Q table. A run holds a handful of
  copies of the transition table (the problem, the agent's view, the belief, the planner's
  model), so a run at the bound stays under about 1 GB.
* :data:`MAX_MAGNITUDE` (10^6): the largest reward scale and query cost. With at most
  :data:`MAX_STEPS` steps every return stays below 2 * 10^13 in magnitude, where float64
  still resolves a hundredth, so no sum overflows to ``inf`` or loses the cents.
* :data:`MAX_PSEUDO_COUNT` (10^6): the largest Beta or Dirichlet prior pseudo-count. Sums
  of ``S`` of them stay exact to far below one observation (a prior worth 10^6 observations
  is already a known parameter for any run within :data:`MAX_STEPS`).
* :data:`MAX_REWARD_LEVELS` (128): the most reward levels ``K`` a categorical reward may
  take. The search tree keys a query's child by the observed level's index in an int8
  (``TreeArrays.node_reward``, with -1 for no observation), so levels 0..127 are all it can
  tell apart; with more, two different observations would share one child.
* :data:`MAX_NODE_VISITS` (2^31 - 1): the visits one tree node or edge can count (int32
  ``node_visits``, ``edge_visits``). A search adds ``sims`` (at most 10^8) to the root; with
  ``reuse=true`` a reused subtree keeps its visits, so a planner must keep
  ``sims * horizon`` within the bound. Every other int32 field of the tree is bounded by
  :data:`MAX_ARRAY_BYTES` (node indices: a tree's float64 node arrays hold at most 16.7
  million nodes; states: ``S <= 4096`` for the ``[S, A, S]`` table) or :data:`MAX_STEPS`
  (depths).
* :data:`MAX_PROBLEM_FILE_BYTES` (16 MiB): the largest problem file read. Parsed into Python
  lists a file takes up to about 20 times its size in memory; the largest table allowed above
  needs far more text than this only when written out in full, and no hand-written or
  generated problem in this project comes near (the example file is 1.5 kB).
* :data:`MAX_RUNS` (100,000): runs one command may ask for (``--seeds``, ``demo --seeds`` and
  ``--runs``, ``evaluate --draws``). 1,000 times the paper's runs per cell (100); each run
  keeps a row of results (``evaluate`` also its problem draw, which is what took 745 GiB at
  10^11 draws), so the bound keeps a command's bookkeeping in megabytes.
* :data:`MAX_WORKERS` (256): worker processes one command may start. Each holds numba and
  its compiled kernels (about 150 MB), so 256 is already about 40 GB; more workers than CPUs
  only adds memory.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from arlkit.errors import ConfigError

__all__ = ["MAX_STEPS", "MAX_ARRAY_BYTES", "MAX_MAGNITUDE", "MAX_PSEUDO_COUNT", "MAX_PROBLEM_FILE_BYTES",
           "MAX_RUNS", "MAX_WORKERS", "MAX_REWARD_LEVELS", "MAX_NODE_VISITS",
           "check_array", "check_steps", "count_text", "episodes_text", "format_bytes"]

MAX_STEPS = 10_000_000
MAX_ARRAY_BYTES = 128 * 2**20
MAX_MAGNITUDE = 1e6
MAX_PSEUDO_COUNT = 1e6
MAX_PROBLEM_FILE_BYTES = 16 * 2**20
MAX_RUNS = 100_000
MAX_WORKERS = 256
MAX_REWARD_LEVELS = int(np.iinfo(np.int8).max) + 1
MAX_NODE_VISITS = int(np.iinfo(np.int32).max)


def format_bytes(n: int | float) -> str:
    """``n`` bytes as a short human-readable size (``"3.2 GB"``)."""
    for unit, size in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}" if n < 1e18 else f"about 10^{math.floor(math.log10(n))} bytes"
    return f"{int(n)} bytes"


def check_array(owner: str, what: str, shape: Sequence[int], itemsize: int = 8) -> None:
    """Refuse, before allocating, an array of ``shape`` (Python ints, so no overflow) whose
    size exceeds :data:`MAX_ARRAY_BYTES`; the error names the array, its shape and its size."""
    nbytes = itemsize
    for n in shape:
        nbytes *= max(int(n), 0)
    if nbytes > MAX_ARRAY_BYTES:
        dims = ", ".join(count_text(n) for n in shape)
        raise ConfigError(f"{owner}: {what} = [{dims}] would take {format_bytes(nbytes)}, more than the "
                          f"{MAX_ARRAY_BYTES // 2**20} MiB arlkit allows per array (arlkit.limits.MAX_ARRAY_BYTES)")


def check_steps(owner: str, steps: int, how: str = "") -> None:
    """Refuse a run of more than :data:`MAX_STEPS` real steps; ``how`` says where the number
    came from (``"30 episodes of 5 steps"``)."""
    if steps > MAX_STEPS:
        what = f"{how} makes {count_text(steps)} steps," if how else f"{count_text(steps)} steps are"
        raise ConfigError(f"{owner}: {what} more than the {MAX_STEPS:,} a run may take "
                          f"(arlkit.limits.MAX_STEPS; the runner keeps 25 bytes per step)")


def episodes_text(episodes: int, length: int) -> str:
    """``"30 episodes of 5 steps"``, for :func:`check_steps`."""
    return f"{count_text(episodes)} episodes of {count_text(length)} step{'' if length == 1 else 's'}"


def count_text(n: int) -> str:
    """A count with thousands separators, or ``about 10^k`` for an absurd one."""
    n = int(n)
    if n < 10**15:
        return f"{n:,}"
    return f"about 10^{len(str(n)) - 1 if n < 10**4000 else math.floor(n.bit_length() * math.log10(2))}"
