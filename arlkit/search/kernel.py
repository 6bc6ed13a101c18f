"""The compiled Monte-Carlo tree search over flat arrays (BAMCP / BAMCP++): the search loop.

One call runs up to ``n_sims`` simulations. Each simulation follows one model from the
root posterior, sampled lazily and marginalised (the belief model,
:mod:`arlkit.search.belief_model`, whose step the loop inlines). A simulation descends the
tree while the expansion part says a node is ready, choosing each ``(i, a)`` with the selection part,
creates at most one node, runs the rollout part from the first node that is not ready, and
hands the path to the backup part.

The kernel's arguments are named tuples of flat arrays (:class:`TreeArrays`,
:class:`BeliefArrays`, :class:`ModelScratch`, :class:`PathScratch`, :class:`SearchSettings`,
:class:`PartParams`, :class:`PartWork`) followed by the parts' kernels, named in
:data:`PART_ARGS`; :mod:`arlkit.search.composed` generates a copy of
:func:`run_simulations` from its signature with the parts bound as globals.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from arlkit.search.belief_model import (BeliefArrays, BetaRewardArrays, CategoricalModelScratch,
                                        CategoricalRewardArrays, ModelScratch, TransitionArrays, belief_view,
                                        mean_rewards, new_model_scratch, sim_step, sim_step_levels)
from arlkit.search.parts import EXPAND, ROLLOUT, BeliefView, kernel_jit
from arlkit.search.slots import LOOP_SLOTS
from arlkit.search.tree import TreeArrays

# Helpers of the simulation loop are inlined into it (numba IR inlining): a call that passes
# the belief tuple would otherwise copy a dozen array structs per simulated step.
_inline_jit = nb.njit(cache=True, nogil=True, _nrt=False, inline="always")

__all__ = ["run_simulations", "new_root", "seed_rng", "extract_subtree", "PART_ARGS", "BetaRewardArrays",
           "CategoricalRewardArrays", "TransitionArrays", "BeliefArrays", "ModelScratch", "CategoricalModelScratch",
           "new_model_scratch", "PathScratch", "SearchSettings", "PartParams", "PartWork", "TreeArrays", "BeliefView", "belief_view", "mean_rewards", "new_path_scratch", "FAULT_FIELDS", "Fault"]

#: The part kernels :func:`run_simulations` takes after its named-tuple arguments, in order
#: (the slots the loop calls, declared in :mod:`arlkit.search.slots`).
PART_ARGS = LOOP_SLOTS

#: Compile-time switch: the composed module of a ``debug=true`` planner sets it, and the
#: kernel then also checks the invariants a backup must keep (every node and edge on the
#: path counted once more, finite values) and numba checks every index. What a part
#: returns (a ``ready`` code, an edge, an action) is checked in every build.
_DEBUG = False


class Fault:
    """Codes of ``PathScratch.fault[0]``: why the kernel stopped before its simulations were
    done (0: it did not). The kernel writes the offending values after the code, in the
    order :data:`FAULT_FIELDS` names, and returns; the planner turns them into one line."""

    NONE = 0
    READY = 1  # the expansion's ready returned a code other than ROLLOUT, EXPAND_WITHOUT_QUERIES, EXPAND
    SELECT = 2  # the selection's select returned an edge that is not open at the node
    CHOOSE = 3  # the rollout's choose returned an action the state does not have
    NODE_VISITS = 4  # debug: a node on the path was not counted exactly once by the backup
    EDGE_VISITS = 5  # debug: an edge on the path was not counted exactly once by the backup
    NOT_FINITE = 6  # debug: the backup left a node value or an edge Q that is inf or nan


#: What ``PathScratch.fault[1:]`` holds for each :class:`Fault` code.
FAULT_FIELDS = {
    Fault.READY: ("code", "node_visits", "depth"),
    Fault.SELECT: ("i", "a", "i_lo", "i_hi", "num_actions_s", "state"),
    Fault.CHOOSE: ("a", "num_actions_s", "state"),
    Fault.NODE_VISITS: ("depth", "node", "before", "after"),
    Fault.EDGE_VISITS: ("depth", "node", "edge", "before", "after"),
    Fault.NOT_FINITE: ("depth", "node", "edge"),
}

# The codes as plain ints, which numba folds into the loop as constants.
_FAULT_READY = int(Fault.READY)
_FAULT_SELECT = int(Fault.SELECT)
_FAULT_CHOOSE = int(Fault.CHOOSE)
_FAULT_NODE_VISITS = int(Fault.NODE_VISITS)
_FAULT_EDGE_VISITS = int(Fault.EDGE_VISITS)
_FAULT_NOT_FINITE = int(Fault.NOT_FINITE)

#: Compile-time switches: the composed module of a planner whose expansion, selection or
#: rollout part asked for the belief (``wants_belief=True``) sets the part's, and the kernel
#: then passes that part ``work.belief`` (a :class:`BeliefView`). The branch not taken is
#: folded away, so a part that did not ask is called, and compiled, exactly as before.
_READY_BELIEF = False
_SELECT_BELIEF = False
_CHOOSE_BELIEF = False

#: Compile-time switch: the composed module of a planner with a categorical reward belief
#: sets it, and the kernel draws rewards with :func:`arlkit.search.belief_model.sim_step_levels`
#: (the branch not taken is folded away, so a Beta-Bernoulli search runs exactly the code it
#: ran before).
_CATEGORICAL = False


class PathScratch(NamedTuple):
    """The current simulation's path, ``[max_depth + 1]`` each: ``node`` (int32; ``node[d]``
    is the node at depth ``d``, ``node[depth]`` the last one), ``edge`` (int32, the edge
    taken at depth ``d`` as ``i * A + a``) and ``net`` (float64, the net reward of that step:
    the reward minus the query cost after a query, the predictive mean without one).

    The kernel's own: ``fault`` (int64 ``[8]``: a :class:`Fault` code and its values, zero
    while every part keeps its contract) and ``visits_before`` (int64 ``[2, max_depth + 1]``:
    in a debug build, the visits of the path's nodes and edges before the backup)."""

    node: np.ndarray
    edge: np.ndarray
    net: np.ndarray
    fault: np.ndarray
    visits_before: np.ndarray


def new_path_scratch(max_depth: int) -> PathScratch:
    """A zeroed :class:`PathScratch` for searches at most ``max_depth`` steps deep."""
    n = max_depth + 1
    return PathScratch(np.zeros(n, dtype=np.int32), np.zeros(n, dtype=np.int32), np.zeros(n),
                       np.zeros(8, dtype=np.int64), np.zeros((2, n), dtype=np.int64))


class SearchSettings(NamedTuple):
    """Fixed for one search: ``root_t`` (the real step), ``horizon``, ``max_depth``,
    ``discount``, ``cost`` (of a query; 0 in regular RL), ``regular_rl`` (every reward is
    observed, so only ``i = 1`` edges exist), ``start_state`` and ``episode_length`` (the
    reset), ``num_actions`` (int64 ``[S]``), ``learn_unobserved`` (the rollout part's
    ``learn`` is also called on unobserved steps, with the posterior-mean reward)."""

    root_t: int
    horizon: int
    max_depth: int
    discount: float
    cost: float
    regular_rl: bool
    start_state: int
    episode_length: int
    num_actions: np.ndarray
    learn_unobserved: bool


class PartParams(NamedTuple):
    """Each part's float64 parameter vector (slots named per part in :mod:`arlkit.search.parts`)."""

    expansion: np.ndarray
    selection: np.ndarray
    backup: np.ndarray
    rollout: np.ndarray


class PartWork(NamedTuple):
    """The parts' workspaces: ``rollout`` ``float64[planes, S, A]`` (the rollout's own),
    ``q_m`` ``[S, A]`` (the real Q-learner, read-only during a search), ``selection``
    ``float64[max_depth + 1, 4]`` (zeroed at the start of each search, kept across its
    chunks; for selection rules that track statistics such as the value range per depth);
    ``belief`` (:class:`BeliefView`, read-only: what a part that opted in reads)."""

    rollout: np.ndarray
    q_m: np.ndarray
    selection: np.ndarray
    belief: BeliefView


@kernel_jit
def seed_rng(seed):
    """Seed the RNG the kernels draw from (numba's, or NumPy's with the JIT disabled)."""
    np.random.seed(seed)


@kernel_jit
def _new_node(tree, state, depth, parent, edge, reward_bit, net):
    n = tree.num_nodes[0]
    tree.node_state[n] = state
    tree.node_depth[n] = depth
    tree.node_visits[n] = 0
    tree.node_value[n] = 0.0
    tree.node_parent[n] = parent
    tree.node_edge[n] = edge
    tree.node_reward[n] = reward_bit
    tree.node_sibling[n] = -1
    tree.node_net[n] = net
    tree.node_children[n] = 0
    A = tree.edge_visits.shape[2]
    for i in range(2):
        for a in range(A):
            tree.edge_visits[n, i, a] = 0
            tree.edge_q[n, i, a] = 0.0
            tree.edge_m2[n, i, a] = 0.0
            tree.edge_child[n, i, a] = -1
    tree.num_nodes[0] = n + 1
    return n


@kernel_jit
def new_root(tree, state):
    """Reset ``tree`` to a single root node in ``state``."""
    tree.num_nodes[0] = 0
    _new_node(tree, state, 0, -1, -1, -1, 0.0)


@_inline_jit
def _find_child(tree, node, i, a, state, reward_bit):
    c = tree.edge_child[node, i, a]
    while c >= 0:
        if tree.node_state[c] == state and tree.node_reward[c] == reward_bit:
            return c
        c = tree.node_sibling[c]
    return -1


@kernel_jit
def run_simulations(tree, belief, model, path, settings, params, work, n_sims, first_sim_id,
                    ready, select, backup, begin, choose, learn):
    """Run up to ``n_sims`` simulations from the root (node 0), numbered from ``first_sim_id``.

    The arguments are the named tuples of this module (``tree``: :class:`TreeArrays`), then
    the parts' kernels (:data:`PART_ARGS`; signatures in :mod:`arlkit.search.parts`).
    :mod:`arlkit.search.composed` compiles a copy of this function with them bound as
    globals, which numba can cache on disk. Every simulation's randomness comes from the
    kernel RNG in order, so running a search in several calls (chunks) gives the same tree
    as one call.

    Returns ``(simulations_done, transitions_simulated)``; fewer simulations than asked
    means the tree is full (the caller grows it and calls again), or, if ``path.fault[0]``
    is not 0, that a part broke its contract (:class:`Fault`; the simulation it broke is
    not counted).
    """
    capacity = tree.node_state.shape[0]
    A = tree.edge_visits.shape[2]
    horizon = settings.horizon
    max_depth = settings.max_depth
    discount = settings.discount
    regular_rl = settings.regular_rl
    num_actions = settings.num_actions
    i_lo = 1 if regular_rl else 0
    L = settings.episode_length
    learn_all = regular_rl or settings.learn_unobserved
    # Steps until the episode ends, this one included (the step with 1 left ends it): counted
    # down rather than taken modulo the episode length at every step (an integer division).
    root_left = L - settings.root_t % L
    steps_total = 0
    for k in range(n_sims):
        if tree.num_nodes[0] + 1 > capacity:
            return k, steps_total
        sim_id = first_sim_id + k
        begin(work.rollout, work.q_m, params.rollout)
        node = 0
        s = np.int64(tree.node_state[0])
        t = np.int64(settings.root_t)
        depth = np.int64(0)
        left = root_left
        leaf_return = 0.0
        while True:
            if t >= horizon or depth >= max_depth:
                break
            remaining = min(horizon - t, max_depth - depth)
            if _READY_BELIEF:
                opened = ready(np.int64(tree.node_visits[node]), depth, remaining, np.int64(tree.node_children[node]),
                               params.expansion, s, work.belief)
            else:
                opened = ready(np.int64(tree.node_visits[node]), depth, remaining, np.int64(tree.node_children[node]),
                               params.expansion)
            if opened < ROLLOUT or opened > EXPAND:
                path.fault[0] = _FAULT_READY
                path.fault[1] = opened
                path.fault[2] = tree.node_visits[node]
                path.fault[3] = depth
                return k, steps_total
            if opened == ROLLOUT:
                # Rollout from this node with non-query actions.
                g = 0.0
                disc = 1.0
                rs = s
                rt = t
                rd = depth
                rleft = left
                while rt < horizon and rd < max_depth:
                    if _CHOOSE_BELIEF:
                        ra = choose(work.rollout, params.rollout, rs, num_actions[rs], work.belief)
                    else:
                        ra = choose(work.rollout, params.rollout, rs, num_actions[rs])
                    if ra < 0 or ra >= num_actions[rs]:
                        path.fault[0] = _FAULT_CHOOSE
                        path.fault[1] = ra
                        path.fault[2] = num_actions[rs]
                        path.fault[3] = rs
                        return k, steps_total
                    if _CATEGORICAL:
                        r, _level, s2, ep_end = sim_step_levels(rs, ra, sim_id, belief, model, settings, regular_rl,
                                                                 rleft == 1)
                    else:
                        r, s2, ep_end = sim_step(rs, ra, sim_id, belief, model, settings, regular_rl, rleft == 1)
                    # A rollout never queries, so only in plain RL does it see rewards (or, with
                    # learn_unobserved, their posterior means: what it knows for free).
                    if learn_all:
                        learn(work.rollout, params.rollout, rs, ra, r, s2, ep_end, num_actions[s2])
                    g += disc * r
                    disc *= discount
                    rs = s2
                    rt += 1
                    rd += 1
                    rleft = L if ep_end else rleft - 1
                    steps_total += 1
                leaf_return = g
                break
            i_hi = 2 if (opened == EXPAND or regular_rl) else 1
            if _SELECT_BELIEF:
                i, a = select(tree, node, depth, max_depth, num_actions[s], i_lo, i_hi, work.selection,
                              params.selection, work.belief)
            else:
                i, a = select(tree, node, depth, max_depth, num_actions[s], i_lo, i_hi, work.selection,
                              params.selection)
            if i < i_lo or i >= i_hi or a < 0 or a >= num_actions[s]:
                path.fault[0] = _FAULT_SELECT
                path.fault[1] = i
                path.fault[2] = a
                path.fault[3] = i_lo
                path.fault[4] = i_hi
                path.fault[5] = num_actions[s]
                path.fault[6] = s
                return k, steps_total
            level = -1
            if _CATEGORICAL:
                r, level, s2, ep_end = sim_step_levels(s, a, sim_id, belief, model, settings, i == 1, left == 1)
            else:
                r, s2, ep_end = sim_step(s, a, sim_id, belief, model, settings, i == 1, left == 1)
            steps_total += 1
            net = r
            reward_bit = -1
            if i == 1:
                # The observation's index: the Bernoulli bit, or the categorical level.
                reward_bit = level if _CATEGORICAL else (1 if r > 0.0 else 0)
                net = r - settings.cost
                learn(work.rollout, params.rollout, s, a, r, s2, ep_end, num_actions[s2])
            elif settings.learn_unobserved:
                learn(work.rollout, params.rollout, s, a, r, s2, ep_end, num_actions[s2])
            path.node[depth] = node
            path.edge[depth] = i * A + a
            path.net[depth] = net
            child = _find_child(tree, node, i, a, s2, reward_bit)
            if child < 0:
                child = _new_node(tree, s2, depth + 1, node, i * A + a, reward_bit, net)
                tree.node_sibling[child] = tree.edge_child[node, i, a]
                tree.edge_child[node, i, a] = child
                tree.node_children[node] += 1
            node = child
            s = np.int64(s2)
            t += 1
            depth += 1
            left = L if ep_end else left - 1
        path.node[depth] = node
        if _DEBUG:
            for d in range(depth + 1):
                path.visits_before[0, d] = tree.node_visits[path.node[d]]
                if d < depth:
                    path.visits_before[1, d] = tree.edge_visits[path.node[d], path.edge[d] // A, path.edge[d] % A]
        backup(tree, path, depth, leaf_return, discount, params.backup)
        if _DEBUG and _backup_fault(tree, path, depth, A):
            return k, steps_total
    return n_sims, steps_total


@_inline_jit
def _backup_fault(tree, path, depth, A):
    """Debug builds: whether the backup broke an invariant (then ``path.fault`` says which):
    every node and edge on the path counted exactly once more, and their values finite."""
    for d in range(depth + 1):
        n = path.node[d]
        if tree.node_visits[n] != path.visits_before[0, d] + 1:
            path.fault[0] = _FAULT_NODE_VISITS
            path.fault[1] = d
            path.fault[2] = n
            path.fault[3] = path.visits_before[0, d]
            path.fault[4] = tree.node_visits[n]
            return True
        if not np.isfinite(tree.node_value[n]):
            path.fault[0] = _FAULT_NOT_FINITE
            path.fault[1] = d
            path.fault[2] = n
            path.fault[3] = -1
            return True
        if d < depth:
            e = path.edge[d]
            if tree.edge_visits[n, e // A, e % A] != path.visits_before[1, d] + 1:
                path.fault[0] = _FAULT_EDGE_VISITS
                path.fault[1] = d
                path.fault[2] = n
                path.fault[3] = e
                path.fault[4] = path.visits_before[1, d]
                path.fault[5] = tree.edge_visits[n, e // A, e % A]
                return True
            if not np.isfinite(tree.edge_q[n, e // A, e % A]):
                path.fault[0] = _FAULT_NOT_FINITE
                path.fault[1] = d
                path.fault[2] = n
                path.fault[3] = e
                return True
    return False


@nb.njit(cache=True, nogil=True)
def extract_subtree(src, root, dst):
    """Copy the subtree of ``src`` below node ``root`` into ``dst`` (renumbered breadth-first,
    ``root`` becoming node 0, depths relative to it). ``dst`` needs capacity for the subtree;
    returns its node count. Used for tree reuse between real steps."""
    n_src = src.num_nodes[0]
    A = src.edge_visits.shape[2]
    new_id = np.full(n_src, -1, dtype=np.int64)
    order = np.empty(n_src, dtype=np.int64)
    order[0] = root
    new_id[root] = 0
    head = 0
    tail = 1
    while head < tail:
        v = order[head]
        head += 1
        for i in range(2):
            for a in range(A):
                c = src.edge_child[v, i, a]
                while c >= 0:
                    new_id[c] = tail
                    order[tail] = c
                    tail += 1
                    c = src.node_sibling[c]
    base_depth = src.node_depth[root]
    for k in range(tail):
        v = order[k]
        dst.node_state[k] = src.node_state[v]
        dst.node_depth[k] = src.node_depth[v] - base_depth
        dst.node_visits[k] = src.node_visits[v]
        dst.node_value[k] = src.node_value[v]
        dst.node_children[k] = src.node_children[v]
        if k == 0:
            dst.node_parent[k] = -1
            dst.node_edge[k] = -1
            dst.node_reward[k] = -1
            dst.node_sibling[k] = -1
            dst.node_net[k] = 0.0
        else:
            dst.node_parent[k] = new_id[src.node_parent[v]]
            dst.node_edge[k] = src.node_edge[v]
            dst.node_reward[k] = src.node_reward[v]
            dst.node_net[k] = src.node_net[v]
            sib = src.node_sibling[v]
            dst.node_sibling[k] = new_id[sib] if sib >= 0 else -1
        for i in range(2):
            for a in range(A):
                dst.edge_visits[k, i, a] = src.edge_visits[v, i, a]
                dst.edge_q[k, i, a] = src.edge_q[v, i, a]
                dst.edge_m2[k, i, a] = src.edge_m2[v, i, a]
                c = src.edge_child[v, i, a]
                dst.edge_child[k, i, a] = new_id[c] if c >= 0 else -1
    dst.num_nodes[0] = tail
    return tail
