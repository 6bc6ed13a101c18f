"""Swappable planner parts: tree expansion and rollout policies, as compiled kernels.

A part is an attrs config (registered through ``register_expansions`` /
``register_rollouts``) whose ``kernels(planner_config, task)`` returns the numba-compiled
functions the search kernel calls, plus a ``float64[:]`` parameter vector. The kernel is
specialised to the functions it is handed, so a third-party part runs as fast as a
built-in one and no Python runs per simulation.

**Expansion** (:class:`ExpansionKernels`)::

    ready(node_visits: int, params: float64[:]) -> bool
        whether UCB may expand the node; otherwise a rollout runs from it.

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
        rewards would exploit information nobody paid for and make not querying look as
        good as querying.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numba as nb
import numpy as np

__all__ = [
    "kernel_jit", "ExpansionKernels", "RolloutKernels",
    "immediate_ready", "delayed_ready",
    "noop_prepare", "noop_begin", "noop_learn",
    "softmax_prepare", "sample_prepared", "episodic_begin", "softmax_choose", "q_learn", "uniform_choose",
]


#: The decorator for kernel functions and parts: ``numba.njit`` with on-disk caching and
#: without reference counting. Kernels never allocate, and skipping the atomic reference
#: counts on every array argument makes a call to a part about 3x cheaper (measured:
#: about 60 ns -> 18 ns for a reward draw with five array arguments).
kernel_jit = nb.njit(cache=True, nogil=True, _nrt=False)


class ExpansionKernels(NamedTuple):
    ready: Callable
    params: np.ndarray


class RolloutKernels(NamedTuple):
    prepare: Callable
    begin: Callable
    choose: Callable
    learn: Callable
    params: np.ndarray
    planes: int


# --- expansion --------------------------------------------------------------------------------
@kernel_jit
def immediate_ready(node_visits, params):
    """BAMCP: a node is expanded from its second visit on (one new node per simulation)."""
    return node_visits >= 1


@kernel_jit
def delayed_ready(node_visits, params):
    """BAMCP++: a leaf first collects ``params[0]`` (K) rollouts."""
    return node_visits >= params[0]


# --- rollout ------------------------------------------------------------------------------------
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
    temp = params[0]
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
    """BAMCP++: each simulation starts its own copy ``Q_pi`` of ``Q_M`` in ``ws[0]``."""
    S, A = qm.shape
    for s in range(S):
        for a in range(A):
            ws[0, s, a] = qm[s, a]


@kernel_jit
def softmax_choose(ws, params, s, num_actions_s):
    """Boltzmann action on ``ws[0, s]`` with temperature ``params[0]``."""
    if num_actions_s == 1:
        return 0
    temp = params[0]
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


@kernel_jit
def q_learn(ws, params, s, a, r, s2, terminal, num_actions_s2):
    """Q-learning on ``ws[0]``: learning rate ``params[1]``, discount ``params[2]``."""
    target = r
    if not terminal:
        best = ws[0, s2, 0]
        for b in range(1, num_actions_s2):
            if ws[0, s2, b] > best:
                best = ws[0, s2, b]
        target += params[2] * best
    ws[0, s, a] += params[1] * (target - ws[0, s, a])


@kernel_jit
def uniform_choose(ws, params, s, num_actions_s):
    if num_actions_s == 1:
        return 0
    return int(np.random.random() * num_actions_s)
