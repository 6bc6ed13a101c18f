"""The built-in backups' kernels: ``mean`` (Monte Carlo averages) and ``bellman`` (max-backups)."""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from arlkit.search.parts.interface import kernel_jit

__all__ = ["BellmanSlot", "mean_backup", "bellman_backup", "bellman_node_value"]


class BellmanSlot(IntEnum):
    """``bellman``: ``POWER`` the exponent of the (shifted) power mean that values a node
    from its edges (``inf``: the max; 1: their visit-weighted mean); ``MIN_VISITS`` the
    visits an edge needs before it counts (a node with no such edge keeps its mean return)."""

    POWER = 0
    MIN_VISITS = 1


@kernel_jit
def mean_backup(tree, path, depth, leaf_return, discount, params):
    """BAMCP: every node and edge on the path averages the returns sampled through it."""
    A = tree.edge_visits.shape[2]
    node = path.node[depth]
    g = leaf_return
    tree.node_visits[node] += 1
    tree.node_value[node] += (g - tree.node_value[node]) / tree.node_visits[node]
    for d in range(depth - 1, -1, -1):
        g = path.net[d] + discount * g
        p = path.node[d]
        e = path.edge[d]
        i = 1 if e >= A else 0  # e = i * A + a with i in {0, 1}: no integer division
        a = e - i * A
        tree.edge_visits[p, i, a] += 1
        q_old = tree.edge_q[p, i, a]
        q = q_old + (g - q_old) / tree.edge_visits[p, i, a]
        tree.edge_q[p, i, a] = q
        tree.edge_m2[p, i, a] += (g - q_old) * (g - q)
        tree.node_visits[p] += 1
        tree.node_value[p] += (g - tree.node_value[p]) / tree.node_visits[p]


@kernel_jit
def bellman_node_value(tree, node, power, min_visits):
    """A node's value for the ``bellman`` backup: the power mean (exponent ``power``, ``inf``
    = max) of the Q of its edges with at least ``max(1, min_visits)`` visits, weighted by
    their visits and shifted by the smallest of them so that it is defined for negative
    values (``m + (sum_e w_e (Q_e - m)^p)^(1/p)``); the node's mean return when no edge
    qualifies (a leaf, or an edge not yet trusted)."""
    A = tree.edge_visits.shape[2]
    need = max(1.0, min_visits)
    best = -np.inf
    lo = np.inf
    total = 0.0
    for i in range(2):
        for a in range(A):
            n = tree.edge_visits[node, i, a]
            if n >= need:
                q = tree.edge_q[node, i, a]
                best = max(best, q)
                lo = min(lo, q)
                total += n
    if total == 0.0:
        return tree.node_value[node]
    if power == np.inf or best == lo:
        return best
    acc = 0.0
    for i in range(2):
        for a in range(A):
            n = tree.edge_visits[node, i, a]
            if n >= need:
                acc += n / total * (tree.edge_q[node, i, a] - lo) ** power
    return lo + acc ** (1.0 / power)


@kernel_jit
def bellman_backup(tree, path, depth, leaf_return, discount, params):
    """Bellman backup: a node is valued by its best edges (:func:`bellman_node_value`), an
    edge by the visit-weighted mean over its observation children ``c`` of ``net(c) +
    discount * V(c)``. Kept incrementally: only the path's child changed, so
    ``Q += (net + discount V'(c) + n(c) discount (V'(c) - V(c)) - Q) / (n(e) + 1)`` with
    ``n(c)`` the child's visits before this one. ``node_value`` stays the mean return (the
    leaf's value and the fallback); ``edge_m2`` collects the returns' spread about Q."""
    A = tree.edge_visits.shape[2]
    power = params[BellmanSlot.POWER]
    min_visits = params[BellmanSlot.MIN_VISITS]
    node = path.node[depth]
    v_before = bellman_node_value(tree, node, power, min_visits)
    g = leaf_return
    tree.node_visits[node] += 1
    tree.node_value[node] += (g - tree.node_value[node]) / tree.node_visits[node]
    v_after = bellman_node_value(tree, node, power, min_visits)
    for d in range(depth - 1, -1, -1):
        child = path.node[d + 1]
        net = path.net[d]
        g = net + discount * g
        p = path.node[d]
        e = path.edge[d]
        i = 1 if e >= A else 0  # e = i * A + a with i in {0, 1}: no integer division
        a = e - i * A
        p_before = bellman_node_value(tree, p, power, min_visits)
        child_visits_before = tree.node_visits[child] - 1
        tree.edge_visits[p, i, a] += 1
        q_old = tree.edge_q[p, i, a]
        q = q_old + (net + discount * v_after + child_visits_before * discount * (v_after - v_before)
                     - q_old) / tree.edge_visits[p, i, a]
        tree.edge_q[p, i, a] = q
        tree.edge_m2[p, i, a] += (g - q_old) * (g - q)
        tree.node_visits[p] += 1
        tree.node_value[p] += (g - tree.node_value[p]) / tree.node_visits[p]
        v_before = p_before
        v_after = bellman_node_value(tree, p, power, min_visits)
