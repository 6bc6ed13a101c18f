"""The search planner's decision rule: which root edge (query, action) its statistics choose.

One rule, read by the planner for its real step (:meth:`SearchPlanner._choose
<arlkit.search.planner.SearchPlanner>`) and by the tools that explain a tree
(:func:`arlkit.explain.best_edge`), so that what a tool says the planner would do is what it does.
"""

from __future__ import annotations

import math

__all__ = ["DECISIONS", "decision_key", "best_edge_of"]

#: The rules ``decision=`` takes.
DECISIONS = ("max-q", "max-visits", "lcb")


def decision_key(rule: str, q: float, n: int, se: float = math.nan, lcb_z: float = 1.0) -> tuple:
    """An edge's rank under ``rule`` (the highest key wins): ``max-q`` (highest Q, then
    visits), ``max-visits`` (most visits, then Q) or ``lcb`` (highest ``Q - lcb_z * SE``;
    an edge without an SE, one visit, ranks below every other)."""
    if rule == "max-visits":
        return (n, q)
    if rule == "lcb":
        return (q - lcb_z * se if math.isfinite(se) else -math.inf, q, n)
    return (q, n)


def best_edge_of(q, visits, se=None, *, rule: str = "max-q", lcb_z: float = 1.0, regular_rl: bool = False,
                 num_actions: int | None = None) -> tuple[int, int] | None:
    """``(i, a)`` of the edge ``rule`` picks from a node's ``[2, A]`` statistics (``q``,
    ``visits``, ``se`` for ``lcb``), the first in ``(i, a)`` order on a tie; the no-query row
    only (``i = 1``) in regular RL; actions below ``num_actions`` (default: all). None when
    no edge was tried."""
    best = None
    for i in range(1 if regular_rl else 0, 2):
        for a in range(visits.shape[1] if num_actions is None else num_actions):
            n = visits[i, a]
            if n <= 0:
                continue
            key = decision_key(rule, float(q[i, a]), int(n), math.nan if se is None else float(se[i, a]), lcb_z)
            if best is None or key > best[0]:
                best = (key, i, a)
    return None if best is None else best[1:]
