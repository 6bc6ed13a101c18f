"""Swappable planner parts (expansion, selection, backup, rollout) as compiled kernels.

A part is an attrs config (registered through ``register_expansions``,
``register_selections``, ``register_backups`` or ``register_rollouts``) whose
``kernels(planner_config, task)`` returns one of the named tuples below: the
numba-compiled functions the search kernel calls, plus a ``float64[:]`` parameter vector.
The kernel is specialised to the functions it is handed, so a third-party part runs as fast
as a built-in one and no Python runs per simulation. Every kernel must be decorated with
:data:`kernel_jit` (or ``numba.njit``) and defined at module level (then the composed kernel
is cached on disk). :mod:`arlkit.search.validate` type-checks each kernel against the
signature below when the planner is composed; ``docs/plugins.md`` has a worked example of
each kind. Integer arguments are int64, real ones float64.

**Expansion** (:class:`ExpansionKernels`)::

    ready(node_visits, depth, remaining, num_children, params) -> int
        whether the search may descend below the node: ROLLOUT (0) runs a rollout from
        it, EXPAND_WITHOUT_QUERIES (1) opens only its non-query edges (i = 0) to the
        selection part, EXPAND (2) opens every edge. ``depth`` counts steps below the root,
        ``remaining`` the steps the search may still simulate below the node (the rest of
        the horizon, capped by the search depth), ``num_children`` the node's child nodes.
        In regular RL every edge is observed, so 1 and 2 both open all of them.

**Selection** (:class:`SelectionKernels`)::

    select(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params) -> (i, a)
        the edge to follow: ``i_lo <= i < i_hi`` (``i = 1``: query), ``0 <= a <
        num_actions_s``. ``tree`` is :class:`arlkit.search.tree.TreeArrays`; ``stats`` is
        ``float64[max_depth + 1, 4]``, zeroed at the start of each search, for rules that
        keep statistics across simulations (the minmax rule's value range per depth).

**Backup** (:class:`BackupKernels`)::

    backup(tree, path, depth, leaf_return, discount, params)
        after every simulation: ``path`` is :class:`arlkit.search.kernel.PathScratch`
        (``path.node[d]``, ``path.edge[d]`` = ``i * A + a`` and ``path.net[d]``, the net
        reward of the step, for ``d < depth``; ``path.node[depth]`` is the last node, where
        the rollout of return ``leaf_return`` started or the horizon was reached). It must
        count the visits of every node and edge on the path (``node_visits``,
        ``edge_visits``: the selection rules read them) and keep ``edge_q``,
        ``node_value`` and ``edge_m2`` (:mod:`arlkit.search.tree`).

**Rollout** (:class:`RolloutKernels`). ``ws`` is the part's workspace,
``float64[planes, S, A]`` (``planes`` chosen by the part); ``qm`` ``[S, A]`` is the
planner's real Q-learner ``Q_M``, trained on real queried steps::

    prepare(ws, qm, params)                     once per real step, before the search
    begin(ws, qm, params)                       at the start of every simulation
    choose(ws, params, s, num_actions_s) -> a   a non-query action for the rollout
    learn(ws, params, s, a, r, s2, terminal, num_actions_s2)
        called on every simulated step whose reward the simulated agent observed: the
        queried steps in the tree (Algorithm 1's Q-LEARN-UPDATE of Q_pi) and, in regular
        RL only, the rollout's steps. A rollout never queries in ARL, so learning from its
        sampled rewards would exploit information nobody paid for and make not querying
        look as good as querying. A part whose ``RolloutKernels.learn_unobserved`` is true
        is also called on every other simulated step, with ``r`` the simulated agent's
        posterior-mean reward of ``(s, a)`` (the root belief updated by the simulation's
        own queried draws): what it knows without paying, so values propagate back
        through unqueried steps (an unavoidable step between a fork and its payoff).

**Parts that read the belief.** A part whose kernels tuple sets ``wants_belief=True``
gets a read-only :class:`BeliefView` of the root posterior and the query cost as one more
argument (``ready`` also gets the node's state before it)::

    ready(node_visits, depth, remaining, num_children, params, state, belief) -> int
    select(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params, belief) -> (i, a)
    choose(ws, params, s, num_actions_s, belief) -> a

The choice is made when the planner is composed (the composed kernel is compiled for it), so
a part that does not opt in is called, and compiled, exactly as before.

**Parameter slots.** Each built-in part names the slots of its parameter vector with an
``IntEnum`` (:class:`DelayedSlot`, :class:`UCBSlot`, :class:`MinMaxSlot`,
:class:`BellmanSlot`, :class:`RolloutSlot`); kernels index ``params[UCBSlot.U]`` (numba reads
the member as a constant) and :func:`slot_vector` builds the vector by name.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Callable, NamedTuple

import numba as nb
import numpy as np

__all__ = [
    "kernel_jit", "BeliefView", "ExpansionKernels", "SelectionKernels", "BackupKernels", "RolloutKernels",
    "ROLLOUT", "EXPAND_WITHOUT_QUERIES", "EXPAND", "slot_vector",
    "DelayedSlot", "UCBSlot", "MinMaxSlot", "MinMaxRange", "BellmanSlot", "RolloutSlot",
    "immediate_ready", "delayed_ready",
    "ucb_select", "minmax_select",
    "mean_backup", "bellman_backup", "bellman_node_value",
    "noop_prepare", "noop_begin", "noop_learn",
    "softmax_prepare", "sample_prepared", "episodic_begin", "softmax_choose", "cached_softmax_choose",
    "q_learn", "cached_q_learn", "uniform_choose",
]


#: The decorator for kernel functions and parts: ``numba.njit`` with on-disk caching and
#: without reference counting. Kernels never allocate, and skipping the atomic reference
#: counts on every array argument makes a call to a part about 3x cheaper (measured:
#: about 60 ns -> 18 ns for a reward draw with five array arguments).
kernel_jit = nb.njit(cache=True, nogil=True, _nrt=False)

# Helpers of the built-in parts, inlined into them.
_inline_jit = nb.njit(cache=True, nogil=True, _nrt=False, inline="always")

#: What an expansion's ``ready`` returns.
ROLLOUT = 0
EXPAND_WITHOUT_QUERIES = 1
EXPAND = 2


class BeliefView(NamedTuple):
    """What a part that opted in (``wants_belief=True`` on its kernels tuple) reads of the
    root belief, passed as the last argument ``belief`` of its ``ready``, ``select`` or
    ``choose``. Every array is a read-only view (a kernel that writes one does not compile):

    ``mean_reward [S, A]`` each pair's posterior-mean reward given the root belief (the
    kernel's own :attr:`arlkit.search.kernel.RewardArrays.mean_reward`; it does not move
    with a simulation's simulated draws); ``reward_alpha``, ``reward_beta`` ``[S, A]`` the
    Beta counts of a Beta-Bernoulli belief (``[1, 1]`` placeholders for a categorical one);
    ``reward_level_counts [S, A, K]`` the Dirichlet counts of a categorical belief (a
    ``[1, 1, 1]`` placeholder for Beta-Bernoulli); ``reward_known [S, A]`` (bool: the pair's
    reward law is known, its counts mean nothing); ``transition_counts [S, A, S]`` the
    Dirichlet counts of the transitions; ``query_cost`` (float64, 0 in regular RL)."""

    mean_reward: np.ndarray
    reward_alpha: np.ndarray
    reward_beta: np.ndarray
    reward_level_counts: np.ndarray
    reward_known: np.ndarray
    transition_counts: np.ndarray
    query_cost: float


class ExpansionKernels(NamedTuple):
    ready: Callable
    params: np.ndarray
    #: ``ready`` takes two more arguments, ``state`` (int64, the node's state) and
    #: ``belief`` (:class:`BeliefView`).
    wants_belief: bool = False


class SelectionKernels(NamedTuple):
    select: Callable
    params: np.ndarray
    #: ``select`` takes one more argument, ``belief`` (:class:`BeliefView`).
    wants_belief: bool = False


class BackupKernels(NamedTuple):
    backup: Callable
    params: np.ndarray


class RolloutKernels(NamedTuple):
    prepare: Callable
    begin: Callable
    choose: Callable
    learn: Callable
    params: np.ndarray
    planes: int
    #: Also call ``learn`` on the simulated steps whose reward nobody observed, with the
    #: simulated agent's posterior-mean reward of the pair (given the root belief and the
    #: simulation's own queried draws: information it paid for), in the tree and in the
    #: rollout; and train the real ``Q_M`` on unqueried real steps the same way.
    learn_unobserved: bool = False
    #: ``choose`` takes one more argument, ``belief`` (:class:`BeliefView`).
    wants_belief: bool = False


def slot_vector(slots: type[IntEnum], **values: float) -> np.ndarray:
    """The float64 parameter vector of a part whose slots ``slots`` names, from values by
    (lower-case) slot name: ``slot_vector(UCBSlot, u=3.0, by_depth=0.0)``. Every slot must be given."""
    names = {m.name.lower(): m for m in slots}
    missing = sorted(set(names) - set(values))
    extra = sorted(set(values) - set(names))
    if missing or extra:
        raise TypeError(f"{slots.__name__}: missing slots {missing}, unknown slots {extra}")
    out = np.zeros(len(names))
    for name, value in values.items():
        out[names[name]] = float(value)
    return out


# --- expansion --------------------------------------------------------------------------------
class DelayedSlot(IntEnum):
    """``delayed``: ``K``, the rollouts a leaf collects before it is expanded."""

    K = 0


@kernel_jit
def immediate_ready(node_visits, depth, remaining, num_children, params):
    """BAMCP: a node is expanded from its second visit on (one new node per simulation)."""
    return EXPAND if node_visits >= 1 else ROLLOUT


@kernel_jit
def delayed_ready(node_visits, depth, remaining, num_children, params):
    """BAMCP++: a leaf first collects ``params[DelayedSlot.K]`` rollouts."""
    return EXPAND if node_visits >= params[DelayedSlot.K] else ROLLOUT


# --- selection --------------------------------------------------------------------------------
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


@_inline_jit
def _untried_first(tree, node, num_actions_s, i_lo, i_hi):
    """A uniformly random untried ``(i, a)`` among the open ones, or ``(-1, -1)`` if every one was tried."""
    untried = 0
    for i in range(i_lo, i_hi):
        for a in range(num_actions_s):
            if tree.edge_visits[node, i, a] == 0:
                untried += 1
    if untried > 0:
        k = int(np.random.random() * untried)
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


# --- backup -----------------------------------------------------------------------------------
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


# --- rollout ------------------------------------------------------------------------------------
class RolloutSlot(IntEnum):
    """Every built-in rollout: ``TEMPERATURE`` of the softmax, ``LEARNING_RATE`` and
    ``DISCOUNT`` of its Q-learning (``q-learner`` and ``random`` do not learn)."""

    TEMPERATURE = 0
    LEARNING_RATE = 1
    DISCOUNT = 2


@kernel_jit
def noop_prepare(ws, qm, params):
    pass


@kernel_jit
def noop_begin(ws, qm, params):
    pass


@kernel_jit
def noop_learn(ws, params, s, a, r, s2, terminal, num_actions_s2):
    pass


@kernel_jit
def softmax_prepare(ws, qm, params):
    """Cumulative softmax(Q_M / temperature) per state into ``ws[0]``: Q_M is fixed during a
    search, so the rollout draws an action with one uniform number and no ``exp``."""
    temp = params[RolloutSlot.TEMPERATURE]
    S, A = qm.shape
    for s in range(S):
        m = -np.inf
        for a in range(A):
            if qm[s, a] > m:
                m = qm[s, a]
        total = 0.0
        for a in range(A):
            total += math.exp((qm[s, a] - m) / temp)
            ws[0, s, a] = total
        for a in range(A):
            ws[0, s, a] /= total


@kernel_jit
def sample_prepared(ws, params, s, num_actions_s):
    """Draw from the cumulative distribution in ``ws[0, s, :num_actions_s]``."""
    if num_actions_s == 1:
        return 0
    last = ws[0, s, num_actions_s - 1]
    x = np.random.random() * last
    for a in range(num_actions_s - 1):
        if x < ws[0, s, a]:
            return a
    return num_actions_s - 1


@kernel_jit
def episodic_begin(ws, qm, params):
    """BAMCP++: each simulation starts its own copy ``Q_pi`` of ``Q_M`` in ``ws[0]``. With the
    cache planes of :func:`cached_softmax_choose` it also starts a new generation
    (``ws[2, 0, 1]`` += 1), which makes every cached softmax row stale at once."""
    S, A = qm.shape
    for s in range(S):
        for a in range(A):
            ws[0, s, a] = qm[s, a]
    if ws.shape[0] > 2 and A > 1:
        ws[2, 0, 1] += 1.0


@kernel_jit
def softmax_choose(ws, params, s, num_actions_s):
    """Boltzmann action on ``ws[0, s]`` with temperature ``params[RolloutSlot.TEMPERATURE]``,
    computed afresh on every call (the reference for :func:`cached_softmax_choose`)."""
    if num_actions_s == 1:
        return 0
    temp = params[RolloutSlot.TEMPERATURE]
    m = -np.inf
    for a in range(num_actions_s):
        if ws[0, s, a] > m:
            m = ws[0, s, a]
    total = 0.0
    for a in range(num_actions_s):
        total += math.exp((ws[0, s, a] - m) / temp)
    x = np.random.random() * total
    acc = 0.0
    for a in range(num_actions_s - 1):
        acc += math.exp((ws[0, s, a] - m) / temp)
        if x < acc:
            return a
    return num_actions_s - 1


#: Relative safety margin of :func:`_two_action_softmax`'s shortcut: far above the rounding
#: error of the few operations on either side (about 1e-15), far below any real gap.
_SHORTCUT_MARGIN = 1e-12


@_inline_jit
def _two_action_softmax(ws, params, s):
    """:func:`softmax_choose` at a state with two actions, the same draw for the same
    uniform number, mostly without the ``exp``.

    With ``x = |Q_0 - Q_1| / T`` the worse action's weight is ``E = exp(-x)`` next to the
    better one's 1, so the better one is drawn when the uniform ``U`` is below ``1 / (1 + E)``.
    Since ``exp(x) >= P = 1 + x + x^2/2 + x^3/6``, ``E <= 1 / P``, and ``U (P + 1) < P`` (with a
    margin) proves the draw picks the better action; ``E`` is computed, exactly as the
    reference computes it, only when that fails, i.e. about as often as the worse action is
    drawn. When ``Q_pi`` changes at every step (``learn_from=estimates``, or regular RL) this
    saves an ``exp`` on most steps; it needs no cached row."""
    temp = params[RolloutSlot.TEMPERATURE]
    q0 = ws[0, s, 0]
    q1 = ws[0, s, 1]
    u = np.random.random()
    x = abs(q0 - q1) / temp
    p = 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0)))
    if q0 >= q1:  # action 0 is the better one
        if u * (p + 1.0) < p * (1.0 - _SHORTCUT_MARGIN):
            return 0
        # the reference's sums: [1, 1 + E]; it draws 0 when u * (1 + E) < 1
        e = math.exp((q1 - q0) / temp)
        return 0 if u * (1.0 + e) < 1.0 else 1
    if u * (p + 1.0) >= 1.0 + _SHORTCUT_MARGIN:
        return 1
    # the reference's sums: [E, E + 1]; it draws 0 when u * (E + 1) < E
    e = math.exp((q0 - q1) / temp)
    return 0 if u * (e + 1.0) < e else 1


@kernel_jit
def cached_softmax_choose(ws, params, s, num_actions_s):
    """:func:`softmax_choose` with the row's cumulative sums of ``exp((Q_pi - max) / T)``
    cached in ``ws[1, s]`` until ``Q_pi[s]`` changes: the row is valid while ``ws[2, s, 0]``
    equals the generation ``ws[2, 0, 1]`` that :func:`episodic_begin` advances for every
    simulation (:func:`cached_q_learn` sets it to -1). The sums are formed in the same order
    as :func:`softmax_choose` forms them, so the draws are bit-for-bit the same; a row is
    recomputed only after its Q changed or a new simulation began, not on every rollout step.
    A state with two actions needs no row: :func:`_two_action_softmax` draws the same action
    with an ``exp`` only when the worse action may be drawn."""
    if num_actions_s == 1:
        return 0
    if num_actions_s == 2:
        return _two_action_softmax(ws, params, s)
    if ws[2, s, 0] != ws[2, 0, 1]:
        temp = params[RolloutSlot.TEMPERATURE]
        m = -np.inf
        for a in range(num_actions_s):
            if ws[0, s, a] > m:
                m = ws[0, s, a]
        acc = 0.0
        for a in range(num_actions_s):
            q = ws[0, s, a]
            # exp(0) is exactly 1: the best action's term needs no exp (half of them at A = 2)
            acc += 1.0 if q == m else math.exp((q - m) / temp)
            ws[1, s, a] = acc
        ws[2, s, 0] = ws[2, 0, 1]
    x = np.random.random() * ws[1, s, num_actions_s - 1]
    for a in range(num_actions_s - 1):
        if x < ws[1, s, a]:
            return a
    return num_actions_s - 1


@_inline_jit
def _q_update(ws, params, s, a, r, s2, terminal, num_actions_s2):
    target = r
    if not terminal:
        best = ws[0, s2, 0]
        for b in range(1, num_actions_s2):
            if ws[0, s2, b] > best:
                best = ws[0, s2, b]
        target += params[RolloutSlot.DISCOUNT] * best
    ws[0, s, a] += params[RolloutSlot.LEARNING_RATE] * (target - ws[0, s, a])


@kernel_jit
def q_learn(ws, params, s, a, r, s2, terminal, num_actions_s2):
    """Q-learning on ``ws[0]``: learning rate and discount from :class:`RolloutSlot`."""
    _q_update(ws, params, s, a, r, s2, terminal, num_actions_s2)


@kernel_jit
def cached_q_learn(ws, params, s, a, r, s2, terminal, num_actions_s2):
    """:func:`q_learn` that also marks the state's cached softmax row stale."""
    _q_update(ws, params, s, a, r, s2, terminal, num_actions_s2)
    ws[2, s, 0] = -1.0


@kernel_jit
def uniform_choose(ws, params, s, num_actions_s):
    if num_actions_s == 1:
        return 0
    return int(np.random.random() * num_actions_s)
