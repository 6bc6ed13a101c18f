"""The built-in selection rules' kernels: ``ucb`` and ``minmax``."""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from arlkit.search.parts.interface import inline_jit, kernel_jit
from arlkit.search.rng import uniform

__all__ = ["UCBSlot", "MinMaxRange", "MinMaxSlot", "ucb_select", "minmax_select"]


class UCBSlot(IntEnum):
    """``ucb``: ``U`` the exploration constant; ``BY_DEPTH`` 1 to scale it by the share of the
    search depth left at the node (``u_scale=depth``), else 0."""

    U = 0
    BY_DEPTH = 1


class MinMaxRange(IntEnum):
    """Where ``minmax`` takes the value range that normalises Q."""

    DEPTH = 0  # every Q seen at this depth of the search so far
    TREE = 1  # every Q seen anywhere in the tree so far (MuZero's MinMaxStats)
    SIBLINGS = 2  # the node's own value and tried edges' Q (mctx's qtransform_by_parent_and_siblings)


# plain ints for the kernels (numba compares an IntEnum member with an int, not with a float)
_RANGE_DEPTH = int(MinMaxRange.DEPTH)
_RANGE_SIBLINGS = int(MinMaxRange.SIBLINGS)


class MinMaxSlot(IntEnum):
    """``minmax``: ``U`` the exploration constant on the normalised [0, 1] scale; ``RANGE`` a
    :class:`MinMaxRange` code."""

    U = 0
    RANGE = 1


@inline_jit
def _untried_first(tree, node, num_actions_s, i_lo, i_hi):
    """A uniformly random untried ``(i, a)`` among the open ones, or ``(-1, -1)`` if every one was tried."""
    untried = 0
    for i in range(i_lo, i_hi):
        for a in range(num_actions_s):
            if tree.edge_visits[node, i, a] == 0:
                untried += 1
    if untried > 0:
        k = int(uniform() * untried)
        for i in range(i_lo, i_hi):
            for a in range(num_actions_s):
                if tree.edge_visits[node, i, a] == 0:
                    if k == 0:
                        return i, a
                    k -= 1
    return -1, -1


@kernel_jit
def ucb_select(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params):
    """UCB over (i, a): untried pairs first (uniformly among them), then the argmax of
    ``Q + u sqrt(log N / n)``. The paper's rule."""
    u = params[UCBSlot.U]
    if params[UCBSlot.BY_DEPTH] != 0.0:
        # UCB's constant should match the range of the returns it compares, which shrinks
        # with the steps left: scale it by the share of the search depth left.
        u = u * (max_depth - depth) / max_depth
    # One pass counts the untried pairs and finds the UCB argmax of the tried ones; only while
    # some pair is untried (a node's first few visits) does a second pass pick one.
    log_n = math.log(max(tree.node_visits[node], 1))
    untried = 0
    best = -np.inf
    bi, ba = i_lo, 0
    for i in range(i_lo, i_hi):
        for a in range(num_actions_s):
            n = tree.edge_visits[node, i, a]
            if n == 0:
                untried += 1
            else:
                v = tree.edge_q[node, i, a] + u * math.sqrt(log_n / n)
                if v > best:
                    best = v
                    bi, ba = i, a
    if untried == 0:
        return bi, ba
    return _untried_first(tree, node, num_actions_s, i_lo, i_hi)


@kernel_jit
def minmax_select(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params):
    """Scale-free UCB: untried pairs first, then the argmax of ``(Q - lo) / (hi - lo) + u
    sqrt(log N / n)``, where ``[lo, hi]`` is the range of the Q values seen (per depth, in
    the whole tree, or among the node's own edges: :class:`MinMaxRange`), as MuZero's
    min-max normalisation and mctx's ``qtransform_by_min_max``. One constant then suits
    every horizon and reward scale. ``stats[row]`` holds ``(seen, lo, hi)``."""
    i, a = _untried_first(tree, node, num_actions_s, i_lo, i_hi)
    if i >= 0:
        return i, a
    lo = np.inf
    hi = -np.inf
    for i in range(i_lo, i_hi):
        for a in range(num_actions_s):
            q = tree.edge_q[node, i, a]
            lo = min(lo, q)
            hi = max(hi, q)
    scope = int(params[MinMaxSlot.RANGE])
    if scope == _RANGE_SIBLINGS:
        lo = min(lo, tree.node_value[node])
        hi = max(hi, tree.node_value[node])
    else:
        row = depth if scope == _RANGE_DEPTH else 0
        if stats[row, 0] == 0.0:
            stats[row, 0] = 1.0
            stats[row, 1] = lo
            stats[row, 2] = hi
        else:
            stats[row, 1] = min(stats[row, 1], lo)
            stats[row, 2] = max(stats[row, 2], hi)
        lo = stats[row, 1]
        hi = stats[row, 2]
    width = max(hi - lo, 1e-12)
    u = params[MinMaxSlot.U]
    log_n = math.log(tree.node_visits[node])
    best = -np.inf
    bi, ba = i_lo, 0
    for i in range(i_lo, i_hi):
        for a in range(num_actions_s):
            n = tree.edge_visits[node, i, a]
            v = (tree.edge_q[node, i, a] - lo) / width + u * math.sqrt(log_n / n)
            if v > best:
                best = v
                bi, ba = i, a
    return bi, ba
