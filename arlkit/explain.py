"""Why a planner did (not) pay to query: its decision read from its own evidence.

Everything here reads what ``agent.action_info`` returned (``root_q`` ``[2, A]``,
``root_visits`` ``[2, A]``, ``root_q_se`` ``[2, A]`` when the planner keeps the edges' second
moments, the step's ``tree``) and never changes it. The recorder's decision log and
``arlkit demo`` use it; nothing here needs the viewer.

* :func:`value_of_information`: the planner's estimate of what a query is worth,
  ``Q(1, a) - Q(0, a)`` for the chosen action (the query cost already inside) with its
  standard error, and whether the difference is within noise.
* :func:`query_consequences`: for the chosen action's query edge at the root, the planner's
  next decision after each possible observed reward (from the tree's children), so that
  "querying would not change what I do next" is visible.
* :func:`explain_decision`: the one-line account the decision log shows.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from arlkit.search.decision import best_edge_of, decision_key

__all__ = ["VOI", "Outcome", "value_of_information", "query_consequences", "consequences_text",
           "explain_decision", "decision_text", "decision_key", "best_edge", "NOISE_Z"]

#: A difference within this many standard errors of zero is "within noise" (about a 95 %
#: two-sided interval for a normal estimate).
NOISE_Z = 2.0


class VOI(NamedTuple):
    """The value of a query for action ``action``: ``diff = Q(1,a) - Q(0,a)`` (the cost ``c``
    is inside ``Q(1,a)``), ``se`` its standard error (``nan`` when the planner reports no
    ``root_q_se`` or an edge has fewer than 2 visits; the two edges' returns come from
    different simulations, so ``se = sqrt(se1^2 + se0^2)``), and ``z = diff / se``;
    ``visits`` ``(n1, n0)``: the two edges' visits when the planner reports them, which say
    why an SE is unknown (an edge with one visit has no spread to measure)."""

    action: int
    diff: float
    se: float
    visits: tuple[int, int] | None = None

    @property
    def z(self) -> float:
        return self.diff / self.se if math.isfinite(self.se) and self.se > 0 else math.nan

    @property
    def within_noise(self) -> bool | None:
        """True if ``|diff| < NOISE_Z * se``; None when the SE is unknown."""
        z = self.z
        return None if not math.isfinite(z) else bool(abs(z) < NOISE_Z)

    def se_unknown_reason(self) -> str:
        """Why :attr:`se` is NaN: an edge visited fewer than twice, or no ``root_q_se``."""
        if self.visits is not None:
            few = [(i, n) for i, n in zip((1, 0), self.visits) if n < 2]
            if few:
                i, n = few[0]
                return (f"Q({i},{self.action}) rests on n = {n} simulation{'s' if n != 1 else ''}, and an SE "
                        f"needs at least 2")
        return "the planner reports no root_q_se"

    def text(self) -> str:
        a = self.action
        head = f"value of a query Q(1,{a})-Q(0,{a}) = {self.diff:+.3f}"
        if not math.isfinite(self.se):
            return head + f" (SE unknown: {self.se_unknown_reason()})"
        head += f" ± {self.se:.3f} (SE)"
        if self.within_noise:
            return head + f": within noise (|z| = {abs(self.z):.1f} < {NOISE_Z:g})"
        better = "querying" if self.diff > 0 else "not querying"
        return head + f": {better} is better by {abs(self.z):.1f} SE"


def value_of_information(info: dict[str, Any], action: int) -> VOI | None:
    """:class:`VOI` of ``action`` from the evidence, or None without both root Q-values."""
    q = info.get("root_q")
    if q is None:
        return None
    q = np.asarray(q, dtype=float)
    a = int(action)
    if q.ndim != 2 or q.shape[0] != 2 or not (0 <= a < q.shape[1]):
        return None
    q1, q0 = q[1, a], q[0, a]
    if not (math.isfinite(q1) and math.isfinite(q0)):
        return None
    se = math.nan
    s = info.get("root_q_se")
    if s is not None:
        s = np.asarray(s, dtype=float)
        if s.shape == q.shape and math.isfinite(s[1, a]) and math.isfinite(s[0, a]):
            se = math.sqrt(s[1, a] ** 2 + s[0, a] ** 2)
    visits = None
    n = info.get("root_visits")
    if n is not None and np.shape(n) == q.shape:
        n = np.asarray(n)
        visits = (int(n[1, a]), int(n[0, a]))
    return VOI(a, float(q1 - q0), float(se), visits)


class Outcome(NamedTuple):
    """One child of a root edge: the observed ``reward`` bit (``-1``: not observed), the
    ``next_state``, the child's ``visits``, and the planner's next decision there
    (``next_query``, ``next_action``, by the planner's own rule: the highest
    ``(Q, visits)`` for the default ``max-q`` rule; ``None`` when no simulation went on from
    the child) with its ``next_q``."""

    reward: int
    next_state: int
    visits: int
    next_query: bool | None
    next_action: int | None
    next_q: float


def best_edge(tree, node: int, regular_rl: bool = False, rule: str = "max-q", lcb_z: float = 1.0):
    """``(i, a)`` of the edge the planner's decision rule (:func:`arlkit.search.decision.best_edge_of`)
    picks at ``node`` (the first in ``(i, a)`` order on a tie), or None when no edge there was tried."""
    ar = tree.arrays
    se = tree.edge_se(node) if rule == "lcb" and hasattr(tree, "edge_se") else None
    return best_edge_of(ar.edge_q[node], ar.edge_visits[node], se, rule=rule, lcb_z=lcb_z, regular_rl=regular_rl)


def _outcomes(tree, i: int, action: int, regular_rl: bool, rule: str, lcb_z: float) -> list[Outcome]:
    ar = tree.arrays
    out = []
    for c in tree.children(0, i, action):
        best = best_edge(tree, c, regular_rl, rule, lcb_z)
        if best is None:
            nq, na, nv = None, None, math.nan
        else:
            bi, ba = best
            nq, na, nv = bool(bi) and not regular_rl, int(ba), float(ar.edge_q[c, bi, ba])
        out.append(Outcome(int(ar.node_reward[c]), int(ar.node_state[c]), int(ar.node_visits[c]), nq, na, nv))
    out.sort(key=lambda o: (o.next_state, o.reward))
    return out


def query_consequences(tree, action: int, regular_rl: bool = False, rule: str = "max-q",
                       lcb_z: float = 1.0) -> dict[str, Any]:
    """What a query of ``action`` at the root would change: ``{"query": [Outcome], "no_query":
    [Outcome], "changes": bool | None}``. ``changes`` is True if, for some next state, the
    next decision differs between the observed rewards; False if it is the same for every
    reward the search tried (for every next state with two decided outcomes); None when
    the tree has no such next state (too few simulations below the query edge). The next
    decision at a child follows the planner's ``rule`` (its ``decision`` key, ``lcb_z``)."""
    query = _outcomes(tree, 1, int(action), regular_rl, rule, lcb_z)
    no_query = [] if regular_rl else _outcomes(tree, 0, int(action), regular_rl, rule, lcb_z)
    decided: dict[int, list[tuple]] = {}  # next state -> the next decisions after each observed reward
    for o in query:
        if o.next_action is not None:
            decided.setdefault(o.next_state, []).append((o.next_query, o.next_action))
    compared = [set(d) for d in decided.values() if len(d) >= 2]
    changes = None if not compared else any(len(d) > 1 for d in compared)
    return {"query": query, "no_query": no_query, "changes": changes}


def _decision_words(query: bool | None, action: int | None, regular_rl: bool) -> str:
    if action is None:
        return "undecided (no simulation went on)"
    return f"a={action}" if regular_rl else f"{'query' if query else 'no query'}, a={action}"


def consequences_text(t: int, action: int, consequences: dict[str, Any], regular_rl: bool = False,
                      max_outcomes: int = 4) -> str:
    """One line, e.g. ``"t=3 if it queried a=1: r=0 -> query, a=0 [n=310]; r=1 -> no query, a=1
    [n=4520]; without a query -> no query, a=1 [n=15000]: the observed reward would change
    the next decision"``."""
    parts = []
    query = consequences["query"]
    shown = sorted(sorted(query, key=lambda o: -o.visits)[:max_outcomes], key=lambda o: (o.next_state, o.reward))
    for o in shown:
        obs = (f"s'={o.next_state}" if regular_rl else f"r={o.reward}") + (
            f" s'={o.next_state}" if not regular_rl and len({x.next_state for x in query}) > 1 else "")
        parts.append(f"{obs} -> {_decision_words(o.next_query, o.next_action, regular_rl)} [n={o.visits}]")
    if len(query) > max_outcomes:
        parts.append(f"({len(query) - max_outcomes} more)")
    head = f"t={t} if it queried a={action}: " if not regular_rl else f"t={t} after a={action}: "
    if not parts:
        return head + "the search never followed the query edge"
    line = head + "; ".join(parts)
    nq = consequences["no_query"]
    if nq and not regular_rl:
        o = max(nq, key=lambda x: x.visits)
        line += f"; without a query -> {_decision_words(o.next_query, o.next_action, regular_rl)} [n={o.visits}]"
    changes = consequences["changes"]
    if regular_rl:
        return line
    if changes is None:
        return line + ": too few simulations below the query edge to tell what the reward would change"
    if changes:
        return line + ": the observed reward would change the next decision"
    return line + ": the next decision is the same whatever reward it observed"


def _fmt(x: float) -> str:
    return "untried" if x is None or not math.isfinite(x) else f"{x:.3f}"


def decision_text(query: bool, action: int, regular_rl: bool = False) -> str:
    return f"a={action}" if regular_rl else f"{'query' if query else 'no query'}, a={action}"


def explain_decision(t: int, state: int, query: bool, action: int, info: dict[str, Any],
                     regular_rl: bool = False, exact_q=None, rule: str = "max-q") -> str:
    """A one-line account of the decision from the root statistics in ``info``, e.g.
    ``"t=4 s=0: no query, a=1: Q(1,1)=19.404 < Q(0,1)=19.460 [n=4830 vs 15113] after 20000
    sims; best other action Q(0,0)=17.897; value of a query Q(1,1)-Q(0,1) = -0.056 ± 0.081
    (SE): within noise (|z| = 0.7 < 2)"``, with the Bayes-optimal answer at the end when
    ``exact_q`` ``[2, A]`` (the exact Q at the current belief) is given. A planner whose
    decision ``rule`` is not ``max-q`` gets it named (its decision may not follow Q alone)."""
    head = f"t={t} s={state}: "
    q = info.get("root_q")
    n = info.get("root_visits")
    if q is None or n is None:
        line = head + decision_text(query, action, regular_rl)
        return line + _exact_clause(exact_q, action, regular_rl)
    q = np.asarray(q, dtype=float)
    n = np.asarray(n)
    sims = int(info.get("sims", int(n.sum())))
    i, a = int(bool(query) or regular_rl), int(action)
    chosen = q[i, a]
    others = [(q[i, b], b) for b in range(q.shape[1]) if b != a and n[i, b] > 0]
    alt = max(others) if others else None
    if regular_rl:
        line = f"{head}a={action}: Q({a})={_fmt(chosen)} [n={int(n[i, a])}]"
        if alt is not None:
            line += f" vs best other Q({alt[1]})={_fmt(alt[0])} [n={int(n[i, alt[1]])}]"
        line += f" after {sims} sims"
        if info.get("stopped_early"):
            line += "; search stopped early at the node bound"
        return line + _exact_clause(exact_q, action, regular_rl)
    q1, q0 = q[1, a], q[0, a]
    if not math.isfinite(q1) or not math.isfinite(q0):
        cmp = "vs"
    elif q1 > q0:
        cmp = ">"
    elif q1 < q0:
        cmp = "<"
    else:
        cmp = "="
    line = (f"{head}{'query' if query else 'no query'}, a={action}: Q(1,{a})={_fmt(q1)} {cmp} "
            f"Q(0,{a})={_fmt(q0)} [n={int(n[1, a])} vs {int(n[0, a])}] after {sims} sims")
    if rule != "max-q":
        line += f" (decision rule {rule})"
    elif cmp == "=":
        line += " (tie broken by visits)"
    if alt is not None:
        line += f"; best other action Q({i},{alt[1]})={_fmt(alt[0])}"
    voi = value_of_information(info, a)
    if voi is not None:
        line += "; " + voi.text()
    if info.get("stopped_early"):
        line += "; search stopped early at the node bound"
    return line + _exact_clause(exact_q, action, regular_rl)


def _exact_clause(exact_q, action: int, regular_rl: bool) -> str:
    if exact_q is None:
        return ""
    q = np.asarray(exact_q, dtype=float)
    rows = [1] if regular_rl else [0, 1]
    best = None
    for i in rows:
        for b in range(q.shape[1]):
            if math.isfinite(q[i, b]) and (best is None or q[i, b] > best[0] + 1e-12):
                best = (q[i, b], i, b)
    if best is None:
        return ""
    _, bi, bb = best
    a = int(action)
    if regular_rl:
        return f"; Bayes-optimal: a={bb} (Q*({bb})={q[1, bb]:.3f})"
    return (f"; Bayes-optimal: {decision_text(bool(bi), bb)} (Q*(1,{a})={_fmt(q[1, a])}, "
            f"Q*(0,{a})={_fmt(q[0, a])})")
