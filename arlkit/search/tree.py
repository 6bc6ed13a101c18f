"""The search tree as flat arrays (struct of arrays).

Node arrays, shape ``[capacity]`` (only the first ``num_nodes`` entries are meaningful):

* ``node_state``    int32: environment state of the node.
* ``node_depth``    int32: steps below the root.
* ``node_visits``   int32: simulations that passed through (or ended at) the node.
* ``node_value``    float64: mean return of those simulations from this node on.
* ``node_parent``   int32: parent node, ``-1`` at the root.
* ``node_edge``     int32: the parent's edge leading here, flattened as ``i * A + a``; ``-1`` at the root.
* ``node_reward``   int8: the observation's reward bit or level: ``-1`` when the edge into the node
  was not a query (the null reward), ``0``/``1`` for an observed failure/success, or the
  observed level's index ``0..K-1`` of a categorical reward (``K <= arlkit.limits.MAX_REWARD_LEVELS``).
* ``node_sibling``  int32: next child of the same parent edge, ``-1`` at the end of the list.
* ``node_net``      float64: the net reward of the step into the node: the observed reward
  minus the query cost after a query, the predictive mean reward without one; 0 at the root.
  It is a function of the node's history (the observation keys the child; the predictive
  mean depends only on the path's observations), so it is exact, and a Bellman backup or a
  value iteration over the tree can read it.
* ``node_children`` int32: number of child nodes (over all edges), for the expansion part.

Edge arrays, shape ``[capacity, 2, A]``, indexed ``[node, i, a]`` (``i = 1``: query):

* ``edge_visits``   int32: times ``(i, a)`` was chosen at the node.
* ``edge_q``        float64: the backup part's value of choosing it (query cost included):
  the mean return after choosing it for the ``mean`` backup.
* ``edge_m2``       float32: sum of squared deviations of the returns sampled through the
  edge (Welford's running second moment, about ``edge_q`` as it was updated), for the
  standard error :meth:`SearchTree.edge_se`; float32 keeps the tree under 200 bytes a node.
* ``edge_child``    int32: first child node, ``-1`` if none.

A child is looked up by its observation: ``s'`` without a query, ``(r, s')`` with one, by
walking the sibling list of ``edge_child[node, i, a]``. Capacity doubles when full, up to
``max_nodes``; at that bound the search stops early and says so (``info["stopped_early"]``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from arlkit.errors import ConfigError
from arlkit.limits import check_array, format_bytes

__all__ = ["SearchTree", "TreeArrays", "NODE_FIELDS", "EDGE_FIELDS", "bytes_per_node", "merged_root"]


class TreeArrays(NamedTuple):
    node_state: np.ndarray
    node_depth: np.ndarray
    node_visits: np.ndarray
    node_value: np.ndarray
    node_parent: np.ndarray
    node_edge: np.ndarray
    node_reward: np.ndarray
    node_sibling: np.ndarray
    node_net: np.ndarray
    node_children: np.ndarray
    edge_visits: np.ndarray
    edge_q: np.ndarray
    edge_m2: np.ndarray
    edge_child: np.ndarray
    num_nodes: np.ndarray  # int64[1]: a counter the kernel advances


#: Each per-node array of :class:`TreeArrays` and its dtype (a saved tree holds the same).
NODE_FIELDS = {
    "node_state": np.int32, "node_depth": np.int32, "node_visits": np.int32, "node_value": np.float64,
    "node_parent": np.int32, "node_edge": np.int32, "node_reward": np.int8, "node_sibling": np.int32,
    "node_net": np.float64, "node_children": np.int32,
}
#: Each per-edge array (shape ``[nodes, 2, A]``) and its dtype.
EDGE_FIELDS = {"edge_visits": np.int32, "edge_q": np.float64, "edge_m2": np.float32, "edge_child": np.int32}


def bytes_per_node(num_actions: int) -> int:
    """Bytes of node and edge storage per tree node with ``num_actions`` actions."""
    node = sum(np.dtype(d).itemsize for d in NODE_FIELDS.values())
    edge = sum(np.dtype(d).itemsize for d in EDGE_FIELDS.values()) * 2 * num_actions
    return node + edge



class SearchTree:
    """A search tree over histories; ``arrays`` is the flat storage the kernels use."""

    def __init__(self, num_actions: int, capacity: int = 1024, max_nodes: int = 10_000_000):
        self.num_actions = int(num_actions)
        self.max_nodes = int(max_nodes)
        cap = max(2, min(int(capacity), self.max_nodes))
        # The edge arrays are the big ones: refuse a huge action count before allocating.
        check_array("search tree", "edge arrays [capacity, 2, A]", (cap, 2, self.num_actions))
        self.arrays = self._allocate(cap)
        self.arrays.num_nodes[0] = 0

    def _allocate(self, cap: int) -> TreeArrays:
        A = self.num_actions
        try:
            nodes = {k: np.empty(cap, dtype=d) for k, d in NODE_FIELDS.items()}
            edges = {k: np.empty((cap, 2, A), dtype=d) for k, d in EDGE_FIELDS.items()}
        except MemoryError:  # below arlkit's bounds, but beyond what this machine (or ulimit) gives
            need = cap * (sum(np.dtype(d).itemsize for d in NODE_FIELDS.values())
                          + 2 * A * sum(np.dtype(d).itemsize for d in EDGE_FIELDS.values()))
            raise ConfigError(f"search tree: out of memory allocating {cap:,} nodes ({format_bytes(need)}); "
                              f"give a smaller capacity or max_nodes") from None
        return TreeArrays(**nodes, **edges, num_nodes=np.zeros(1, dtype=np.int64))

    @property
    def capacity(self) -> int:
        return int(self.arrays.node_state.shape[0])

    @property
    def num_nodes(self) -> int:
        return int(self.arrays.num_nodes[0])

    @property
    def nbytes(self) -> int:
        return int(sum(a.nbytes for a in self.arrays))

    def grow(self) -> bool:
        """Double the capacity (bounded by ``max_nodes``). Returns False at the bound."""
        old = self.capacity
        new = min(old * 2, self.max_nodes)
        if new <= old:
            return False
        bigger = self._allocate(new)
        n = self.num_nodes
        for src, dst in zip(self.arrays[:-1], bigger[:-1]):
            dst[:n] = src[:n]
        bigger.num_nodes[0] = n
        self.arrays = bigger
        return True

    # --- reading the tree ------------------------------------------------------------------
    def root_q(self) -> np.ndarray:
        """``[2, A]`` mean return of each root edge; NaN where never tried."""
        q = self.arrays.edge_q[0].copy()
        q[self.arrays.edge_visits[0] == 0] = np.nan
        return q

    def root_visits(self) -> np.ndarray:
        """``[2, A]`` visit count of each root edge."""
        return self.arrays.edge_visits[0].copy()

    def edge_se(self, node: int = 0) -> np.ndarray:
        """``[2, A]`` standard error of each edge's Q at ``node``: the spread of the returns
        sampled through the edge over the root of its visits, ``sqrt(m2 / (n - 1) / n)``;
        NaN below 2 visits. Exact for the ``mean`` backup (the SE of a mean of returns); for
        a backup whose Q is not the mean of the returns (``bellman``) the spread is measured
        about the edge's Q, which adds the gap between the two, so the SE is conservative."""
        n = self.arrays.edge_visits[node].astype(np.float64)
        m2 = self.arrays.edge_m2[node].astype(np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            se = np.sqrt(np.maximum(m2, 0.0) / (n - 1.0) / n)
        se[n < 2] = np.nan
        return se

    def root_q_se(self) -> np.ndarray:
        """``[2, A]`` standard error of each root edge's Q (:meth:`edge_se` at the root)."""
        return self.edge_se(0)

    def children(self, node: int, query: int, action: int) -> list[int]:
        out = []
        c = int(self.arrays.edge_child[node, query, action])
        while c >= 0:
            out.append(c)
            c = int(self.arrays.node_sibling[c])
        return out

    def copy(self) -> "SearchTree":
        """A trimmed, independent copy (the planner builds a new tree every real step)."""
        n = self.num_nodes
        out = SearchTree.__new__(SearchTree)
        out.num_actions = self.num_actions
        out.max_nodes = self.max_nodes
        out.arrays = TreeArrays(*(a[:n].copy() for a in self.arrays[:-1]),
                                num_nodes=self.arrays.num_nodes.copy())
        return out

    def to_networkx(self):
        """The tree as a ``networkx.DiGraph``.

        Node attributes: ``state``, ``depth``, ``visits``, ``value``, ``reward`` (-1: not
        observed). Edge attributes (parent -> child): ``query`` (bool), ``action``,
        ``edge_visits`` and ``edge_q`` of the parent's ``(i, a)`` edge.
        """
        import networkx as nx

        g = nx.DiGraph()
        ar = self.arrays
        A = self.num_actions
        n = self.num_nodes
        for v in range(n):
            g.add_node(v, state=int(ar.node_state[v]), depth=int(ar.node_depth[v]),
                       visits=int(ar.node_visits[v]), value=float(ar.node_value[v]),
                       reward=int(ar.node_reward[v]))
            p = int(ar.node_parent[v])
            if p >= 0:
                e = int(ar.node_edge[v])
                i, a = divmod(e, A)
                g.add_edge(p, v, query=bool(i), action=a, edge_visits=int(ar.edge_visits[p, i, a]),
                           edge_q=float(ar.edge_q[p, i, a]))
        return g


def merged_root(trees: list[SearchTree]) -> dict[str, np.ndarray]:
    """The root statistics of independent trees searched from the same root (root
    parallelisation), as if one tree had taken all their simulations: ``root_visits`` summed
    per root edge; ``root_q`` the visit-weighted mean of the trees' Qs (for the ``mean``
    backup, the sum of every tree's returns over the summed visits: exactly the mean of all
    the returns); ``root_q_se`` from the pooled second moment, the trees' own plus
    ``n_k (q_k - q)^2`` per tree (Chan et al.'s parallel variance), so that it is the SE of
    the mean of all the returns. NaN where no tree tried an edge (Q) or below 2 visits (SE).
    One tree's statistics are returned as the tree itself gives them (bit for bit)."""
    if len(trees) == 1:
        (tree,) = trees
        return {"root_q": tree.root_q(), "root_visits": tree.root_visits(), "root_q_se": tree.root_q_se()}
    visits = np.stack([t.arrays.edge_visits[0] for t in trees]).astype(np.int64)
    q = np.stack([t.arrays.edge_q[0] for t in trees])
    m2 = np.stack([np.maximum(t.arrays.edge_m2[0].astype(np.float64), 0.0) for t in trees])
    n = visits.sum(axis=0)
    weights = visits.astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        # a tree that never tried an edge holds no Q there (its slot is 0 or stale): weight 0
        mean = (np.where(visits > 0, q, 0.0) * weights).sum(axis=0) / n
        spread = np.where(visits > 0, weights * (q - mean) ** 2, 0.0).sum(axis=0)
        pooled = (m2 * (visits > 0)).sum(axis=0) + spread
        se = np.sqrt(pooled / (n - 1.0) / n)
    mean[n == 0] = np.nan
    se[n < 2] = np.nan
    return {"root_q": mean, "root_visits": n.astype(trees[0].arrays.edge_visits.dtype), "root_q_se": se}
