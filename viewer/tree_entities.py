"""A search tree as Rerun graph entities: which nodes are drawn, where, in which colour and with
which labels, and the chosen path through them.

:func:`log_search_tree` writes ``{entity}`` (``GraphNodes`` and directed ``GraphEdges``: node
ids are the flat-array indices as strings, ``"0"`` the root; an edge into a node is orange
for a query, blue for no query, and green on the chosen path) and ``{entity}/labels`` (the
same positions, labelled, for the most visited nodes and the chosen path, so that a large
tree keeps readable labels). :class:`arlkit_viewer.recorder.RerunRecorder` calls it after each
real step's search, and ``arlkit view-tree`` for saved trees.
"""

from __future__ import annotations

import numpy as np

from arlkit_viewer.blueprint import TREE_HALF_WIDTH, TREE_HEIGHT
from arlkit_viewer.layout import tidy_layout
from arlkit_viewer.recording_file import import_rerun

__all__ = ["log_search_tree", "chosen_path", "QUERY_COLOR", "NO_QUERY_COLOR", "ROOT_COLOR", "PATH_COLOR"]

# Colours (RGB): the edge into a node was a query / not a query / the root / on the chosen path.
QUERY_COLOR = (230, 120, 30)
NO_QUERY_COLOR = (50, 110, 220)
ROOT_COLOR = (120, 120, 120)
PATH_COLOR = (60, 190, 80)


def _edge_array(first: list[str], second: list[str]):
    """Edges as an Arrow struct array (20x faster for rr.GraphEdges than a list of pairs)."""
    import pyarrow as pa

    fields = [pa.field("first", pa.utf8(), nullable=False), pa.field("second", pa.utf8(), nullable=False)]
    return pa.StructArray.from_arrays([pa.array(first, pa.utf8()), pa.array(second, pa.utf8())], fields=fields)


def chosen_path(tree, decision, regular_rl: bool = False, rule: str = "max-q", lcb_z: float = 1.0) -> list[int]:
    """Node ids of the chosen path: the root, the child of the decision's ``(i, a)`` edge
    with the most visits, then at each node the child of the edge the planner's decision
    rule picks there (``rule``, ``lcb_z``: its ``decision`` keys) with the most visits,
    down to a leaf."""
    from arlkit.explain import best_edge

    ar = tree.arrays
    path = [0]
    edge = (int(bool(decision[0]) or regular_rl), int(decision[1]))
    node = 0
    while edge is not None:
        kids = tree.children(node, *edge)
        if not kids:
            break
        node = max(kids, key=lambda c: (int(ar.node_visits[c]), -c))
        path.append(int(node))
        edge = best_edge(tree, node, regular_rl, rule, lcb_z)
    return path


def log_search_tree(rec, entity: str, tree, nodes: np.ndarray, path: list[int], label_limit: int):
    """Log ``tree``'s ``nodes`` (ids closed under parents) to ``entity`` of the recording stream
    ``rec``, ``path`` (node ids, root first) in green, and the labels of the ``label_limit`` most
    visited nodes and of the path to ``{entity}/labels``."""
    rr = import_rerun()
    ar = tree.arrays
    if path:
        nodes = np.union1d(nodes, np.asarray(path, dtype=np.int64))
    A = tree.num_actions
    pos = tidy_layout(ar, nodes)
    # Fit the layout into the fixed frame: x spread over the width, 250 units a level
    # until the height is used up.
    lo, hi = float(pos[:, 0].min()), float(pos[:, 0].max())
    if hi > lo:
        pos[:, 0] = (pos[:, 0] - 0.5 * (lo + hi)) * (2.0 * TREE_HALF_WIDTH / (hi - lo))
    else:
        pos[:, 0] = 0.0
    levels = float(pos[:, 1].max())
    if levels > 0:
        pos[:, 1] *= min(250.0, TREE_HEIGHT / levels)
    visits = ar.node_visits[nodes].astype(np.float64)
    vmax = max(1.0, float(visits.max()))
    radii = 4.0 + 20.0 * np.sqrt(visits / vmax)
    parent = ar.node_parent[nodes]
    edge = ar.node_edge[nodes]
    qi = np.where(edge >= 0, edge // A, -1)
    colors = np.empty((nodes.size, 3), dtype=np.uint8)
    colors[:] = NO_QUERY_COLOR
    colors[qi == 1] = QUERY_COLOR
    on_path = np.isin(nodes, np.asarray(path, dtype=np.int64))
    colors[on_path] = PATH_COLOR
    colors[parent < 0] = ROOT_COLOR
    state = ar.node_state[nodes]
    value = ar.node_value[nodes]
    reward = ar.node_reward[nodes]
    labels = []
    for k in range(nodes.size):
        if parent[k] < 0:
            head = "root"
        else:
            i, a = divmod(int(edge[k]), A)
            head = f"q a{a} r{int(reward[k])}" if i else f"a{a}"
        labels.append(f"{head} s{int(state[k])}\nn={int(visits[k])} v={float(value[k]):.2f}")
    ids = [str(int(v)) for v in nodes]
    has_parent = parent >= 0
    edges = _edge_array([str(int(pv)) for pv in parent[has_parent]], [str(int(v)) for v in nodes[has_parent]])
    rec.log(entity, rr.GraphNodes(ids, positions=pos, colors=colors, labels=labels, radii=radii, show_labels=False),
            rr.GraphEdges(edges, graph_type=rr.GraphType.Directed))
    # Labels for the most visited nodes and the chosen path, drawn over the circles at the
    # same positions (a graph's labels are all on or all off, and all on is unreadable).
    top = np.argsort(-visits, kind="stable")[:label_limit]
    show = np.union1d(top, np.flatnonzero(on_path))
    rec.log(f"{entity}/labels", rr.GraphNodes([ids[k] for k in show], positions=pos[show], colors=colors[show],
                                              labels=[labels[k] for k in show], show_labels=True))
