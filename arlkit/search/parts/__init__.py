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

from arlkit.search.parts.interface import (EXPAND, EXPAND_WITHOUT_QUERIES, ROLLOUT, BackupKernels, BeliefView,
                                           ExpansionKernels, RolloutKernels, SelectionKernels, inline_jit, kernel_jit,
                                           slot_vector)
from arlkit.search.rng import uniform
from arlkit.search.parts.expansion import DelayedSlot, delayed_ready, immediate_ready
from arlkit.search.parts.selection import MinMaxRange, MinMaxSlot, UCBSlot, minmax_select, ucb_select
from arlkit.search.parts.backup import BellmanSlot, bellman_backup, bellman_node_value, mean_backup
from arlkit.search.parts.rollout import (RolloutSlot, cached_q_learn, cached_softmax_choose, episodic_begin, noop_begin,
                                         noop_learn, noop_prepare, q_learn, sample_prepared, softmax_choose,
                                         softmax_prepare, uniform_choose)

__all__ = [
    "kernel_jit", "inline_jit", "BeliefView", "ExpansionKernels", "SelectionKernels", "BackupKernels", "RolloutKernels",
    "ROLLOUT", "EXPAND_WITHOUT_QUERIES", "EXPAND", "slot_vector", "uniform",
    "DelayedSlot", "UCBSlot", "MinMaxSlot", "MinMaxRange", "BellmanSlot", "RolloutSlot",
    "immediate_ready", "delayed_ready",
    "ucb_select", "minmax_select",
    "mean_backup", "bellman_backup", "bellman_node_value",
    "noop_prepare", "noop_begin", "noop_learn",
    "softmax_prepare", "sample_prepared", "episodic_begin", "softmax_choose", "cached_softmax_choose",
    "q_learn", "cached_q_learn", "uniform_choose",
]
