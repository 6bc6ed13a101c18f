"""Choosing which tree nodes to show and where to draw them.

Both functions work on the flat arrays of :class:`arlkit.search.tree.SearchTree` and never
touch the search kernel: they run between chunks of simulations, on the observer's side.

* :func:`select_nodes`: the ``limit`` most-visited nodes, always including the root and
  closed under parents (every selected node's parent is selected), so the drawing is one
  connected tree. A parent is visited at least as often as each of its children, so
  ordering by (visits descending, depth ascending, id ascending) puts every parent before
  its children and any prefix of that order is parent-closed.
* :func:`tidy_layout`: a layered tidy tree layout: depth on the y axis (downwards), leaves
  placed left to right in depth-first order one slot apart, each parent centred over its
  first and last child. Children are ordered by the edge into them (``i * A + a``, so the
  non-query edges come first), then by the observed reward, then by the next state, so the
  same tree always draws the same way.
"""

from __future__ import annotations

import numpy as np

__all__ = ["select_nodes", "tidy_layout", "DEFAULT_NODE_LIMIT"]

#: Default bound on the number of nodes logged per tree.
DEFAULT_NODE_LIMIT = 300


def select_nodes(arrays, limit: int = DEFAULT_NODE_LIMIT) -> np.ndarray:
    """Ids (``int64``, sorted ascending) of at most ``limit`` nodes: most-visited first,
    always containing the root (node 0) and the parent of every node they contain."""
    n = int(arrays.num_nodes[0])
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    limit = max(1, int(limit))
    if n <= limit:
        return np.arange(n, dtype=np.int64)
    visits = arrays.node_visits[:n].astype(np.int64)
    depth = arrays.node_depth[:n].astype(np.int64)
    ids = np.arange(n, dtype=np.int64)
    # lexsort: the last key is the primary one.
    order = np.lexsort((ids, depth, -visits))
    chosen = order[:limit]
    # Defensive closure under parents (the ordering already guarantees it when every parent
    # has at least its children's visits; a custom kernel might not keep that invariant).
    keep = np.zeros(n, dtype=np.bool_)
    keep[chosen] = True
    keep[0] = True
    parent = arrays.node_parent[:n]
    missing = np.flatnonzero(keep & (parent >= 0))
    missing = missing[~keep[parent[missing]]]
    while missing.size:
        p = parent[missing]
        keep[p] = True
        missing = p[(parent[p] >= 0)]
        missing = missing[~keep[parent[missing]]]
    return np.flatnonzero(keep).astype(np.int64)


def tidy_layout(arrays, nodes: np.ndarray, *, dx: float = 1.0, dy: float = 1.0) -> np.ndarray:
    """``[len(nodes), 2]`` positions (x, y) of ``nodes`` (a parent-closed set containing the
    root, as from :func:`select_nodes`), in the same order as ``nodes``."""
    nodes = np.asarray(nodes, dtype=np.int64)
    m = nodes.size
    pos = np.zeros((m, 2), dtype=np.float64)
    if m == 0:
        return pos
    index = {int(v): k for k, v in enumerate(nodes)}
    parent = arrays.node_parent[nodes]
    edge = arrays.node_edge[nodes]
    reward = arrays.node_reward[nodes]
    state = arrays.node_state[nodes]
    children: list[list[int]] = [[] for _ in range(m)]
    roots = []
    # Sort once by (edge, reward, state, id); appending in that order keeps each list sorted.
    for k in np.lexsort((nodes, state, reward, edge)):
        p = int(parent[k])
        if p >= 0 and p in index:
            children[index[p]].append(int(k))
        else:
            roots.append(int(k))
    depth = arrays.node_depth[nodes].astype(np.float64)
    x = np.zeros(m)
    next_leaf = 0.0
    for r in roots:
        stack = [(r, False)]
        while stack:
            k, done = stack.pop()
            kids = children[k]
            if not kids:
                x[k] = next_leaf
                next_leaf += 1.0
            elif done:
                x[k] = 0.5 * (x[kids[0]] + x[kids[-1]])
            else:
                stack.append((k, True))
                stack.extend((c, False) for c in reversed(kids))
    # Centre the drawing on the root.
    x -= x[roots[0]] if roots else 0.0
    pos[:, 0] = x * dx
    pos[:, 1] = (depth - depth.min()) * dy
    return pos
