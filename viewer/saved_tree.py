"""``arlkit view-tree``: saved search trees (``arlkit run --save-tree DIR``) logged to Rerun
with every node, or the nodes a depth or visits filter keeps, instead of the live
recording's cap of ``max_tree_nodes`` (300) most-visited nodes.

    arlkit view-tree trees/ --out trees.rrd --max-depth 6 --min-visits 5
    arlkit view trees.rrd

Each saved step is logged on the ``step`` timeline under ``search/tree`` (the same drawing
as a recording's: query edges orange, the chosen path green, labels on the most visited
nodes). The trees are read by :func:`arlkit.search.treefile.load_tree`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from arlkit.cli.common import bounded, output_path
from arlkit.errors import ArlkitError

__all__ = ["filter_nodes", "log_saved_trees", "add_view_tree", "cmd_view_tree"]

#: Above this many nodes in one drawing the viewer slows to a crawl; say so, but draw them.
LARGE_TREE = 20_000


def filter_nodes(arrays, max_depth: int | None = None, min_visits: int = 0) -> np.ndarray:
    """Ids (sorted) of the nodes at depth <= ``max_depth`` with at least ``min_visits``
    visits, and every ancestor of those (so the drawing stays one tree with its root)."""
    n = int(arrays.num_nodes[0])
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    keep = arrays.node_visits[:n] >= int(min_visits)
    if max_depth is not None:
        keep &= arrays.node_depth[:n] <= int(max_depth)
    keep[0] = True
    parent = arrays.node_parent[:n]
    missing = np.flatnonzero(keep & (parent >= 0))
    missing = missing[~keep[parent[missing]]]
    while missing.size:  # a custom backup may not keep parents' visits >= children's
        keep[parent[missing]] = True
        missing = parent[missing]
        missing = missing[(parent[missing] >= 0) & ~keep[parent[missing]]]
    return np.flatnonzero(keep).astype(np.int64)


def _sources(source: str) -> list[Path]:
    from arlkit.search.treefile import saved_trees

    p = Path(source)
    if p.is_dir():
        found = saved_trees(p)
        if not found:
            raise ArlkitError(f"{source}: no saved trees here (step-NNNNNN.npz; write them with arlkit run "
                              "--save-tree DIR)")
        return found
    return [p]


def log_saved_trees(source: str, out: str, *, max_depth: int | None = None, min_visits: int = 0,
                    steps: list[int] | None = None) -> list[dict]:
    """Log the saved trees of ``source`` (a folder or one ``.npz``/``.json``) to the recording
    ``out``; ``steps`` picks some of a folder's. Returns one row per tree: ``step``,
    ``num_nodes``, ``logged`` (nodes drawn)."""
    import rerun.blueprint as rrb

    from arlkit.search.treefile import load_tree
    from arlkit_viewer.recorder import RerunRecorder
    from arlkit_viewer.tree_entities import chosen_path

    loaded = [load_tree(p) for p in _sources(source)]  # every file is checked before the recording opens
    if steps is not None:
        wanted = set(steps)
        loaded = [t for t in loaded if int(t.header.get("step", -1)) in wanted]
        if not loaded:
            raise ArlkitError(f"{source}: no saved tree of step {', '.join(map(str, sorted(wanted)))}")
    recorder = RerunRecorder(out, send_blueprint=False, exact=False, label_limit=40)
    recorder.rec.send_blueprint(rrb.Blueprint(rrb.GraphView(origin="search/tree", name="saved search tree")))
    rows = []
    try:
        for saved in loaded:
            tree, head = saved
            nodes = filter_nodes(tree.arrays, max_depth, min_visits)
            d = head.get("decision")
            path = [] if d is None else chosen_path(tree, (d["query"], d["action"]), bool(head.get("regular_rl")),
                                                    str(head.get("decision_rule", "max-q")),
                                                    float(head.get("lcb_z", 1.0)))
            path = [v for v in path if v in set(nodes.tolist())]
            recorder.rec.reset_time()
            recorder.rec.set_time("step", sequence=int(head.get("step", 0)))
            recorder.log_tree(tree, nodes=nodes, path=path)
            rows.append({"step": int(head.get("step", 0)), "num_nodes": tree.num_nodes, "logged": int(nodes.size)})
    finally:
        recorder.close()
    return rows


def add_view_tree(p):
    p.add_argument("source", help="a folder of saved trees (arlkit run --save-tree DIR) or one step-NNNNNN.npz")
    p.add_argument("--out", required=True, type=output_path, metavar="FILE.rrd", help="the recording to write")
    p.add_argument("--max-depth", type=bounded(int, ge=0), default=None, help="draw nodes down to this depth only")
    p.add_argument("--min-visits", type=bounded(int, ge=0), default=0,
                   help="draw only nodes with at least this many visits (default 0: all)")
    p.add_argument("--step", type=bounded(int, ge=0), action="append", default=None,
                   help="only this step's tree (repeatable)")


def cmd_view_tree(args) -> int:
    rows = log_saved_trees(args.source, args.out, max_depth=args.max_depth, min_visits=args.min_visits,
                           steps=args.step)
    for r in rows:
        print(f"step {r['step']}: {r['logged']:,} of {r['num_nodes']:,} nodes")
    big = max(r["logged"] for r in rows)
    if big > LARGE_TREE:
        print(f"the largest drawing has {big:,} nodes; the viewer may be slow (filter with --max-depth or "
              "--min-visits)")
    print(f"recording written to {args.out}  (open it with: arlkit view {args.out})")
    return 0
