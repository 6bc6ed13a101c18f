"""Root parallelisation: the trees of one search (``threads=N``), each a lane with its own
tree, scratch arrays, random stream and quota of simulations, merged at the root by the planner
(:class:`arlkit.search.search_agent.SearchPlanner`)."""

from __future__ import annotations

import os

import attrs
import numpy as np

from arlkit.search import kernel as K
from arlkit.search.tree import SearchTree

__all__ = ["available_cores", "tree_seed", "share", "shutdown_executors", "Lane"]


def available_cores() -> int:
    """The cores this process may run on (``threads=auto``): its CPU affinity where the
    system reports one, else the machine's CPU count."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def tree_seed(step_seed: int, index: int) -> int:
    """The seed of tree ``index``'s random stream in a search whose seed is ``step_seed`` (one
    draw from the planner's generator per real step): tree 0 uses ``step_seed`` itself, so
    that ``threads=1`` is the search it always was; tree ``k >= 1`` a 31-bit word of
    ``SeedSequence([step_seed, k])``, a stream independent of the others'."""
    if index == 0:
        return int(step_seed)
    return int(np.random.SeedSequence([int(step_seed), int(index)]).generate_state(1, dtype=np.uint32)[0] >> 1)


def share(total: int, parts: int, k: int) -> int:
    """Part ``k``'s share when ``total`` is split as evenly as possible into ``parts``."""
    return total // parts + (1 if k < total % parts else 0)


def shutdown_executors(executors):
    """Stop each executor without waiting (the planner's finalizer: a dropped planner's threads end)."""
    for ex in executors:
        ex.shutdown(wait=False)


@attrs.define
class Lane:
    """One tree of a search: the tree, its scratch arrays, its quota of simulations and its
    progress (``last``: simulations of its latest call, ``last_cpu`` its thread's CPU time,
    ``cpu`` their sum; ``stopped``: full at its node bound);
    ``rng_state``: its NumPy generator state between turns when the JIT is disabled."""

    tree: SearchTree
    model: K.ModelScratch
    path: K.PathScratch
    work: K.PartWork
    quota: int
    reused_nodes: int
    done: int = 0
    transitions: int = 0
    calls: int = 0
    last: int = 0
    stopped: bool = False
    cpu: float = 0.0
    last_cpu: float = 0.0
    rng_state: object = None
