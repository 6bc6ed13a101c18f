"""The built-in rollouts' kernels: ``q-learner``, ``episodic`` and ``random``, and their shared pieces."""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from arlkit.search.parts.interface import inline_jit, kernel_jit
from arlkit.search.rng import uniform

__all__ = ["RolloutSlot", "noop_prepare", "noop_begin", "noop_learn", "softmax_prepare", "sample_prepared",
           "episodic_begin", "softmax_choose", "cached_softmax_choose", "q_learn", "cached_q_learn", "uniform_choose"]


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
    x = uniform() * last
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
    x = uniform() * total
    acc = 0.0
    for a in range(num_actions_s - 1):
        acc += math.exp((ws[0, s, a] - m) / temp)
        if x < acc:
            return a
    return num_actions_s - 1


#: Relative safety margin of :func:`_two_action_softmax`'s shortcut: far above the rounding
#: error of the few operations on either side (about 1e-15), far below any real gap.
_SHORTCUT_MARGIN = 1e-12


@inline_jit
def _exp_lower_bound(x):
    """``P(x) = 1 + x + x^2/2 + x^3/6 <= exp(x)`` for ``x >= 0``: the softmax shortcuts bound a
    worse action's weight ``exp(-x)`` by ``1 / P(x)`` without an ``exp``."""
    return 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0)))


@inline_jit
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
    u = uniform()
    p = _exp_lower_bound(abs(q0 - q1) / temp)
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


@inline_jit
def _certain_best(ws, params, s, num_actions_s, u):
    """The best action of ``ws[0, s, :num_actions_s]`` if :func:`softmax_choose` certainly
    draws it from the uniform number ``u``, else -1; no ``exp``.

    :func:`_two_action_softmax`'s bound for any number of actions. The best action ``j`` (the
    first of the maxima) has weight 1 and each other action ``b`` the weight
    ``E_b = exp(-x_b) <= 1 / P(x_b)`` (``x_b = (max - Q_b) / T``, :func:`_exp_lower_bound`). With ``B`` and ``F`` the
    sums of those bounds over the actions before and after ``j``, the reference's cumulative
    sums put ``u * total`` at or past every sum before ``j`` when ``u (1 + B) >= B`` and below
    ``j``'s own when ``u (1 + F) < 1``, whatever the weights are within their bounds; both
    are tested with :data:`_SHORTCUT_MARGIN`. When the best action is likely (a low
    temperature, a clear gap) this decides most draws without the row's ``exp``."""
    temp = params[RolloutSlot.TEMPERATURE]
    j = 0
    m = ws[0, s, 0]
    for a in range(1, num_actions_s):
        if ws[0, s, a] > m:
            m = ws[0, s, a]
            j = a
    before = 0.0
    after = 0.0
    for a in range(num_actions_s):
        if a != j:
            bound = 1.0 / _exp_lower_bound((m - ws[0, s, a]) / temp)
            if a < j:
                before += bound
            else:
                after += bound
    if u * (1.0 + after) < 1.0 - _SHORTCUT_MARGIN and u * (1.0 + before) >= before * (1.0 + _SHORTCUT_MARGIN):
        return j
    return -1


@kernel_jit
def cached_softmax_choose(ws, params, s, num_actions_s):
    """:func:`softmax_choose` with the row's cumulative sums of ``exp((Q_pi - max) / T)``
    cached in ``ws[1, s]`` until ``Q_pi[s]`` changes: the row is valid while ``ws[2, s, 0]``
    equals the generation ``ws[2, 0, 1]`` that :func:`episodic_begin` advances for every
    simulation (:func:`cached_q_learn` sets it to -1). The sums are formed in the same order
    as :func:`softmax_choose` forms them, so the draws are bit-for-bit the same; a row is
    recomputed only after its Q changed or a new simulation began, not on every rollout step,
    and not even then when :func:`_certain_best` shows that the draw picks the best action.
    A state with two actions needs no row: :func:`_two_action_softmax` draws the same action
    with an ``exp`` only when the worse action may be drawn."""
    if num_actions_s == 1:
        return 0
    if num_actions_s == 2:
        return _two_action_softmax(ws, params, s)
    u = uniform()
    if ws[2, s, 0] != ws[2, 0, 1]:
        best = _certain_best(ws, params, s, num_actions_s, u)
        if best >= 0:
            return best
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
    x = u * ws[1, s, num_actions_s - 1]
    for a in range(num_actions_s - 1):
        if x < ws[1, s, a]:
            return a
    return num_actions_s - 1


@inline_jit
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
    return int(uniform() * num_actions_s)
