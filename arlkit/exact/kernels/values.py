"""Q at one belief, the decision it gives, and the backward induction that fills every layer's
values ``V*`` (with each layer's decisions)."""

from __future__ import annotations

import numpy as np

from arlkit.exact.kernels.base import NO_POSITIONS, TIE_TOLERANCE, core_jit, inline_jit, jit
from arlkit.exact.kernels.counts import canonical_key, is_episode_end, search_key, unrank_counts

__all__ = ["q_at", "q_at_core", "choose", "choose_core", "backward", "layer_decisions"]


@inline_jit
def _value_at(m, keys, offsets, values, pos, t1, s2, c, inc, work):
    """V*(t1, s2, c + e_inc), or NaN if that belief was not enumerated. ``pos``
    ``[S * rank_space]`` int32 maps a key to its place in layer t1 (-1: absent) when the
    caller has loaded that layer into it; an empty ``pos`` means binary search instead."""
    key = canonical_key(m, s2, c, inc, work)
    if key < 0:
        return np.nan
    lo = offsets[t1]
    if pos.shape[0] > 0:
        k = pos[key]
        return values[lo + k] if k >= 0 else np.nan
    k = search_key(keys, lo, offsets[t1 + 1], key)
    return values[k] if k >= 0 else np.nan


@inline_jit
def _predictive(m, j, c, p):
    """Fill ``p`` ``[K]`` with the posterior predictive of pair ``j``'s levels given the
    counts ``c``: ``(prior + count) / (prior sum + total count)``, the last level one minus
    the others (so that with Beta's two levels it is ``p, 1 - p``, as a Beta posterior)."""
    K = m.num_levels
    total = m.prior_sum[j]
    for lv in range(K):
        total += c[K * j + lv]
    rest = 1.0
    for lv in range(K - 1):
        p[lv] = (m.prior[j, lv] + c[K * j + lv]) / total
        rest -= p[lv]
    p[K - 1] = rest


@core_jit
def q_at_core(m, keys, offsets, values, pos, t, s, c, work, q, p):
    q[:, :] = np.nan
    last = t + 1 == m.horizon
    end = is_episode_end(m, t)
    gamma = m.discount
    missing = 0
    K = m.num_levels
    for a in range(m.num_actions[s]):
        j = m.pair_slot[s, a]
        if j >= 0:
            _predictive(m, j, c, p)
            r = 0.0
            for lv in range(K):
                r += m.levels[j, lv] * p[lv]
        else:
            r = m.rbar_fixed[s, a]
        cont_same = 0.0
        cont_seen = 0.0
        if not last:
            nsucc = 1 if end else m.succ_n[s, a]
            for k in range(nsucc):
                s2 = m.start_state if end else m.succ_s[s, a, k]
                prob = 1.0 if end else m.succ_p[s, a, k]
                if j < 0 or not m.regular_rl:
                    v = _value_at(m, keys, offsets, values, pos, t + 1, s2, c, -1, work)
                    if np.isnan(v):
                        missing += 1
                    cont_same += prob * v
                if j >= 0:
                    acc = 0.0
                    for lv in range(K):
                        v = _value_at(m, keys, offsets, values, pos, t + 1, s2, c, K * j + lv, work)
                        if np.isnan(v):
                            missing += 1
                        acc += p[lv] * v
                    cont_seen += prob * acc
        if m.regular_rl:
            q[1, a] = r + gamma * (cont_seen if j >= 0 else cont_same)
        else:
            q[0, a] = r + gamma * cont_same
            # Querying a pair without counts observes nothing that matters: it only costs c.
            q[1, a] = (r - m.cost + gamma * cont_seen) if j >= 0 else q[0, a] - m.cost
    return missing


@jit
def q_at(m, keys, offsets, values, t, s, c, work, q):
    """Fill ``q`` ``[2, A]`` with the exact Q of every (query, action) pair at the belief
    ``(t, s, c)`` (``c`` in any order; NaN where unavailable: unavailable actions, and the
    no-query row in regular RL). Returns the number of failed look-ups (0 unless the belief
    is not reachable from the prior)."""
    return q_at_core(m, keys, offsets, values, NO_POSITIONS, t, s, c, work, q, np.empty(m.num_levels))


@core_jit
def choose_core(q, num_actions_s):
    vmax = -np.inf
    for i in range(2):
        for a in range(num_actions_s):
            if not np.isnan(q[i, a]) and q[i, a] > vmax:
                vmax = q[i, a]
    tol = TIE_TOLERANCE * max(1.0, abs(vmax))
    for i in range(2):
        for a in range(num_actions_s):
            if not np.isnan(q[i, a]) and q[i, a] >= vmax - tol:
                return i, a, vmax
    return 0, 0, vmax


@core_jit
def choose(q, num_actions_s):
    """``(i, a, V)``: the maximum ``V`` of ``q`` ``[2, A]`` and the first pair within the tie
    tolerance of it, no-query (i = 0) before query, then the lowest action."""
    return choose_core(q, num_actions_s)




@core_jit
def _backward_core(m, keys, offsets, values, pos, dense, c, work, q, p):
    missing = 0
    for t in range(m.horizon - 1, -1, -1):
        if dense and t + 1 < m.horizon:
            if t + 2 < m.horizon:  # clear layer t + 2, load layer t + 1
                for idx in range(offsets[t + 2], offsets[t + 3]):
                    pos[keys[idx]] = -1
            lo = offsets[t + 1]
            for idx in range(lo, offsets[t + 2]):
                pos[keys[idx]] = idx - lo
        for idx in range(offsets[t], offsets[t + 1]):
            s = keys[idx] // m.rank_space
            unrank_counts(keys[idx] % m.rank_space, m.binom, m.max_total, c)
            missing += q_at_core(m, keys, offsets, values, pos, t, s, c, work, q, p)
            values[idx] = choose_core(q, m.num_actions[s])[2]
    return missing


@jit
def backward(m, keys, offsets, values, max_actions, dense):
    """Fill ``values`` with V* of every stored belief, layer ``T-1`` down to 0. With
    ``dense``, look-ups go through a position table of ``S * rank_space`` int32 instead of
    binary search. Returns the number of failed look-ups (0 unless a bug)."""
    d = m.prior.shape[0] * m.num_levels
    c = np.zeros(d, dtype=np.int64)
    work = np.zeros(d, dtype=np.int64)
    q = np.empty((2, max_actions))
    pos = np.full(m.rank_space * m.num_actions.shape[0] if dense else 0, -1, dtype=np.int32)
    return _backward_core(m, keys, offsets, values, pos, dense, c, work, q, np.empty(m.num_levels))


@core_jit
def _decisions_core(m, keys, offsets, values, t, query, action, counts, work, q, p):
    lo = offsets[t]
    for k in range(query.shape[0]):
        s = keys[lo + k] // m.rank_space
        unrank_counts(keys[lo + k] % m.rank_space, m.binom, m.max_total, counts[k])
        q_at_core(m, keys, offsets, values, NO_POSITIONS, t, s, counts[k], work, q, p)
        i, a, _ = choose_core(q, m.num_actions[s])
        query[k] = i
        action[k] = a


@jit
def layer_decisions(m, keys, offsets, values, t, max_actions):
    """The Bayes decision at every stored belief of layer ``t``: ``query`` ``[n]`` int64 (the
    Q row), ``action`` ``[n]`` int64, ``counts`` ``[n, d]`` int64 (canonical)."""
    d = m.prior.shape[0] * m.num_levels
    n = offsets[t + 1] - offsets[t]
    query = np.zeros(n, dtype=np.int64)
    action = np.zeros(n, dtype=np.int64)
    counts = np.zeros((n, d), dtype=np.int64)
    _decisions_core(m, keys, offsets, values, t, query, action, counts, np.zeros(d, dtype=np.int64),
                    np.empty((2, max_actions)), np.empty(m.num_levels))
    return query, action, counts
