"""Planner parts that read the belief: the worked examples of docs/plugins.md's "Parts that
read the belief". Each part's kernels tuple sets ``wants_belief=True``, so its kernel gets a
read-only ``BeliefView`` (the root posterior's per-pair mean rewards and counts, and the query
cost) as its last argument.

- ``belief-puct`` (selection): PUCT whose prior over actions puts ``prior_weight`` on the
  action with the largest posterior-mean reward in the node's state and spreads the rest
  evenly; a query edge and a non-query edge of the same action share its prior.
- ``belief-greedy`` (rollout): the action with the largest posterior-mean reward, every step.
- ``belief-query-gate`` (expansion): BAMCP's immediate expansion that opens a node's query
  edges only where querying can teach something (some action of the node's state has an
  unknown reward) and costs at most ``max_cost``.
- ``belief-writer`` (selection): writes into the view, which must not compile.
"""

import math

import attrs
import numpy as np

from arlkit import component, hookimpl, param
from arlkit.search.parts import (EXPAND, EXPAND_WITHOUT_QUERIES, ROLLOUT, ExpansionKernels, RolloutKernels,
                                 SelectionKernels, kernel_jit, noop_begin, noop_learn, noop_prepare)


@kernel_jit
def greedy_action(mean_reward, s, num_actions_s):
    """The action of state ``s`` with the largest posterior-mean reward (the first of equals)."""
    best = 0
    for a in range(1, num_actions_s):
        if mean_reward[s, a] > mean_reward[s, best]:
            best = a
    return best


# --- PUCT with a posterior-mean greedy prior ---------------------------------------------------
@kernel_jit
def puct_select(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params, belief):
    """argmax over open (i, a) of ``Q + c P(a) / (i_hi - i_lo) sqrt(max(N, 1)) / (1 + n)``."""
    c = params[0]
    weight = params[1]
    s = tree.node_state[node]
    greedy = greedy_action(belief.mean_reward, s, num_actions_s)
    root_n = math.sqrt(max(tree.node_visits[node], 1))
    share = 1.0 / (i_hi - i_lo)
    best = -np.inf
    bi, ba = i_lo, 0
    for i in range(i_lo, i_hi):
        for a in range(num_actions_s):
            prior = (1.0 - weight) / num_actions_s + (weight if a == greedy else 0.0)
            v = tree.edge_q[node, i, a] + c * prior * share * root_n / (1.0 + tree.edge_visits[node, i, a])
            if v > best:
                best = v
                bi, ba = i, a
    return bi, ba


@component("selection", "belief-puct")
@attrs.frozen
class BeliefPUCT:
    """PUCT whose prior favours the action with the largest posterior-mean reward."""

    puct_c: float = param(2.0, "PUCT exploration constant, in units of return", ge=0.0)
    prior_weight: float = param(0.8, "prior mass on the posterior-mean greedy action (the rest is spread evenly)",
                                ge=0.0, le=1.0)

    def kernels(self, planner, task):
        return SelectionKernels(puct_select, np.array([self.puct_c, self.prior_weight]), wants_belief=True)


# --- a rollout greedy on posterior means --------------------------------------------------------
@kernel_jit
def greedy_choose(ws, params, s, num_actions_s, belief):
    return greedy_action(belief.mean_reward, s, num_actions_s)


@component("rollout", "belief-greedy")
@attrs.frozen
class BeliefGreedyRollout:
    """Rolls out with the action of largest posterior-mean reward (given the root belief)."""

    def kernels(self, planner, task):
        return RolloutKernels(noop_prepare, noop_begin, greedy_choose, noop_learn, np.zeros(1), 1,
                              wants_belief=True)


# --- an expansion that opens query edges only where a query can pay -----------------------------
@kernel_jit
def query_gate_ready(node_visits, depth, remaining, num_children, params, state, belief):
    if node_visits < 1:
        return ROLLOUT
    if belief.query_cost > params[0]:
        return EXPAND_WITHOUT_QUERIES
    for a in range(belief.reward_known.shape[1]):
        if not belief.reward_known[state, a]:
            return EXPAND
    return EXPAND_WITHOUT_QUERIES


@component("expansion", "belief-query-gate")
@attrs.frozen
class BeliefQueryGate:
    """Immediate expansion; query edges open only where a reward is unknown and the cost is at most max_cost."""

    max_cost: float = param(1.0, "the largest query cost at which query edges are opened", ge=0.0)

    def kernels(self, planner, task):
        return ExpansionKernels(query_gate_ready, np.array([self.max_cost]), wants_belief=True)


# --- a selection that writes into the read-only view --------------------------------------------
@kernel_jit
def writing_select(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params, belief):
    belief.mean_reward[0, 0] = 1.0
    return i_lo, 0


@component("selection", "belief-writer")
@attrs.frozen
class BeliefWriter:
    """Tries to change the posterior it is shown."""

    def kernels(self, planner, task):
        return SelectionKernels(writing_select, np.zeros(1), wants_belief=True)


@hookimpl
def register_expansions(register):
    register(BeliefQueryGate)


@hookimpl
def register_selections(register):
    register(BeliefPUCT)
    register(BeliefWriter)


@hookimpl
def register_rollouts(register):
    register(BeliefGreedyRollout)
