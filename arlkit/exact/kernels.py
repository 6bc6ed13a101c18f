"""Compiled kernels of the exact solver: count-table ranks, belief-state enumeration, the
backward induction, Q at one belief and the forward evaluation of the Bayes policy.

A belief state is ``(t, s, c)``: time, state and the count vector ``c`` ``[d]`` int64 with
``d = K * num_pairs``; ``c[K j + k]`` is how often level ``k`` of counted pair ``j`` was seen
(``K`` reward levels per pair; Beta-Bernoulli rewards are ``K = 2`` with the levels
``(scale, 0)``, so ``c[2j]`` and ``c[2j + 1]`` are the successes and failures). Every count
vector has ``sum(c) <= max_total``, and is ranked in the combinatorial number system (a
bijection onto ``0 .. rank_space - 1``), so that the state is one int64 key
``s * rank_space + rank(c)``.

Layers: the states of time ``t`` are ``keys[offsets[t]:offsets[t + 1]]``, sorted, with their
values ``V*`` in ``values`` at the same positions. Stored states are canonical: within each
group of exchangeable pairs (``group_lo[g] .. group_hi[g] - 1``) the pairs' count tuples are
sorted, so a state and its mirror images are one entry.

Layout of the code: each public function allocates what it needs and hands it to a core
loop compiled without reference counting (``_core_jit``), whose helpers are inlined, as in
:mod:`arlkit.search.kernel`: the model is a tuple of a dozen arrays, and counting references
to each at every helper call cost more than the arithmetic.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

__all__ = ["KernelModel", "rank_counts", "unrank_counts", "canonicalise", "expand_layer", "expand_layer_dense",
           "backward", "q_at", "choose", "forward", "layer_decisions", "TIE_TOLERANCE"]

_jit = nb.njit(cache=True, nogil=True)
_core_jit = nb.njit(cache=True, nogil=True, _nrt=False)
_inline_jit = nb.njit(cache=True, nogil=True, _nrt=False, inline="always")

#: Two Q-values within ``TIE_TOLERANCE * max(1, |V|)`` are a tie. Ties go to no-query before
#: query, then to the lowest action, so that the policy is a function of the belief and
#: rounding noise (about 1e-15 here) never decides.
TIE_TOLERANCE = 1e-9

_NO_POS = np.empty(0, dtype=np.int32)  # "no position table": look-ups binary-search


class KernelModel(NamedTuple):
    """The problem as the kernels see it. ``S`` states, ``A`` actions, ``P`` counted pairs,
    ``K`` reward levels per pair, ``G`` groups of exchangeable pairs, ``d = K P``."""

    num_actions: np.ndarray   # [S] int64
    pair_slot: np.ndarray     # [S, A] int64: the counted pair j of (s, a), or -1 (no counts)
    rbar_fixed: np.ndarray    # [S, A] float64: expected reward of a pair without counts
    succ_n: np.ndarray        # [S, A] int64: number of next states with P > 0
    succ_s: np.ndarray        # [S, A, S] int64: those next states (first succ_n entries)
    succ_p: np.ndarray        # [S, A, S] float64: their probabilities
    prior: np.ndarray         # [P, K] float64: Dirichlet prior of pair j (Beta: alpha, beta)
    prior_sum: np.ndarray     # [P] float64: prior[j].sum(), added left to right
    levels: np.ndarray        # [P, K] float64: the reward of each level (Beta: scale, 0)
    num_levels: int           # K
    group_lo: np.ndarray      # [G] int64: first pair of each exchangeable group
    group_hi: np.ndarray      # [G] int64: one past its last pair
    binom: np.ndarray         # [max_total + d + 1, d + 1] int64: binomial coefficients
    horizon: int
    episode_length: int
    start_state: int
    discount: float
    cost: float
    regular_rl: bool
    max_total: int
    rank_space: int


# --- count vectors ------------------------------------------------------------------------
@_inline_jit
def rank_counts(c, binom, max_total):
    """The rank of ``c`` among all count vectors of its length with sum <= max_total."""
    d = c.shape[0]
    rank = 0
    rem = max_total
    for i in range(d):
        k = d - i - 1
        v = c[i]
        if v > 0:
            # completions with c[i] = 0 .. v-1, summed by the hockey-stick identity
            rank += binom[rem + k + 1, k + 1] - binom[rem - v + k + 1, k + 1]
        rem -= v
    return rank


@_core_jit
def unrank_counts(rank, binom, max_total, out):
    """Write the count vector of ``rank`` into ``out`` ``[d]``."""
    d = out.shape[0]
    rem = max_total
    for i in range(d):
        k = d - i - 1
        v = 0
        while True:
            block = binom[rem - v + k, k]  # vectors with this prefix and c[i] = v
            if rank < block:
                break
            rank -= block
            v += 1
        out[i] = v
        rem -= v


@_inline_jit
def _tuple_greater(c, i, j, K):
    """Whether pair ``i``'s count tuple is lexicographically greater than pair ``j``'s."""
    for k in range(K):
        if c[K * i + k] != c[K * j + k]:
            return c[K * i + k] > c[K * j + k]
    return False


@_inline_jit
def canonicalise(c, group_lo, group_hi, K):
    """Sort the pairs' count tuples (``K`` counts each) within every exchangeable group,
    lexicographically, in place (insertion sort by adjacent swaps: groups are small)."""
    for g in range(group_lo.shape[0]):
        lo = group_lo[g]
        hi = group_hi[g]
        for j in range(lo + 1, hi):
            i = j
            while i > lo and _tuple_greater(c, i - 1, i, K):
                for k in range(K):
                    tmp = c[K * i + k]
                    c[K * i + k] = c[K * (i - 1) + k]
                    c[K * (i - 1) + k] = tmp
                i -= 1


@_inline_jit
def _canonical_key(m, s, c, inc, work):
    """The key of the canonical form of ``(s, c + e_inc)`` (``inc < 0``: ``c`` itself), or
    -1 if the counts exceed ``max_total`` (never for a reachable belief)."""
    d = c.shape[0]
    total = 0
    for i in range(d):
        work[i] = c[i]
        total += c[i]
    if inc >= 0:
        work[inc] += 1
        total += 1
    if total > m.max_total:
        return -1
    canonicalise(work, m.group_lo, m.group_hi, m.num_levels)
    return s * m.rank_space + rank_counts(work, m.binom, m.max_total)


@_inline_jit
def _is_episode_end(m, t):
    return (t + 1) % m.episode_length == 0 or t + 1 == m.horizon


# --- sorted key sets (numba's np.unique and argsort cost seconds to compile; np.sort less) --
@_jit
def _sorted_unique(a):
    """The distinct values of ``a`` in increasing order."""
    b = np.sort(a)
    n = 0
    for i in range(b.shape[0]):
        if n == 0 or b[i] != b[n - 1]:
            b[n] = b[i]
            n += 1
    return b[:n]


@_jit
def _merge_unique(a, b):
    """The union of two sorted arrays of distinct values, sorted."""
    out = np.empty(a.shape[0] + b.shape[0], dtype=a.dtype)
    i = j = n = 0
    while i < a.shape[0] or j < b.shape[0]:
        if j == b.shape[0] or (i < a.shape[0] and a[i] < b[j]):
            out[n] = a[i]
            i += 1
        elif i == a.shape[0] or b[j] < a[i]:
            out[n] = b[j]
            j += 1
        else:
            out[n] = a[i]
            i += 1
            j += 1
        n += 1
    return out[:n]


@_inline_jit
def _search(keys, lo, hi, key):
    """The index of ``key`` in the sorted ``keys[lo:hi]``, or -1."""
    a, b = lo, hi
    while a < b:
        mid = (a + b) >> 1
        if keys[mid] < key:
            a = mid + 1
        else:
            b = mid
    return a if a < hi and keys[a] == key else -1


# --- enumeration --------------------------------------------------------------------------
@_core_jit
def _successor_keys(m, s, c, t, end, buf, n, work):
    """Append to ``buf`` (from ``n``) the canonical key of every belief reachable in one step
    from ``(t, s, c)`` under any decision; returns the new ``n``."""
    for a in range(m.num_actions[s]):
        j = m.pair_slot[s, a]
        nsucc = 1 if end else m.succ_n[s, a]
        for k in range(nsucc):
            s2 = m.start_state if end else m.succ_s[s, a, k]
            if j < 0 or not m.regular_rl:  # the counts stay as they are
                buf[n] = _canonical_key(m, s2, c, -1, work)
                n += 1
            if j >= 0:  # the reward was observed (a query, or regular RL): one belief per level
                K = m.num_levels
                for lv in range(K):
                    buf[n + lv] = _canonical_key(m, s2, c, K * j + lv, work)
                n += K
    return n


@_core_jit
def _candidates_core(m, keys, first, t, buf, max_out, c, work):
    """Fill ``buf`` with the successor keys of ``keys[first:]`` until it could overflow;
    returns ``(next index to expand, number written)``."""
    end = _is_episode_end(m, t)
    n = 0
    idx = first
    while idx < keys.shape[0] and n + max_out <= buf.shape[0]:
        s = keys[idx] // m.rank_space
        unrank_counts(keys[idx] % m.rank_space, m.binom, m.max_total, c)
        n = _successor_keys(m, s, c, t, end, buf, n, work)
        idx += 1
    return idx, n


@_jit
def expand_layer(m, keys, t, chunk, max_out):
    """The sorted canonical keys of every belief reachable at ``t + 1`` from the layer
    ``keys`` of time ``t``, under any policy. Candidates are deduplicated by sorting, at most
    ``chunk`` (>= ``max_out``, the most successors of one belief) at a time."""
    d = m.prior.shape[0] * m.num_levels
    c = np.zeros(d, dtype=np.int64)
    work = np.zeros(d, dtype=np.int64)
    buf = np.empty(chunk, dtype=np.int64)
    out = np.empty(0, dtype=np.int64)
    idx = 0
    while True:
        idx, n = _candidates_core(m, keys, idx, t, buf, max_out, c, work)
        out = _merge_unique(out, _sorted_unique(buf[:n]))
        if idx >= keys.shape[0]:
            return out


@_core_jit
def _dense_core(m, keys, first, t, seen, out, n_out, buf, c, work):
    """Append the successor keys of ``keys[first:]`` not yet ``seen`` to ``out`` until it
    could overflow; returns ``(next index to expand, number in out)``."""
    end = _is_episode_end(m, t)
    idx = first
    max_out = buf.shape[0]
    while idx < keys.shape[0] and n_out + max_out <= out.shape[0]:
        s = keys[idx] // m.rank_space
        unrank_counts(keys[idx] % m.rank_space, m.binom, m.max_total, c)
        n = _successor_keys(m, s, c, t, end, buf, 0, work)
        for k in range(n):
            key = buf[k]
            if not seen[key]:
                seen[key] = True
                out[n_out] = key
                n_out += 1
        idx += 1
    return idx, n_out


@_jit
def expand_layer_dense(m, keys, t, seen, max_out):
    """:func:`expand_layer` deduplicating through ``seen`` ``[S * rank_space]`` bool (all
    False on entry and on return), so that only distinct keys are kept and sorted."""
    d = m.prior.shape[0] * m.num_levels
    c = np.zeros(d, dtype=np.int64)
    work = np.zeros(d, dtype=np.int64)
    buf = np.empty(max_out, dtype=np.int64)
    out = np.empty(max(4 * max_out, 2 * keys.shape[0]), dtype=np.int64)
    idx, n_out = 0, 0
    while True:
        idx, n_out = _dense_core(m, keys, idx, t, seen, out, n_out, buf, c, work)
        if idx >= keys.shape[0]:
            break
        grown = np.empty(out.shape[0] * 2, dtype=np.int64)
        grown[:n_out] = out[:n_out]
        out = grown
    out = np.sort(out[:n_out])
    for k in range(n_out):
        seen[out[k]] = False
    return out


# --- one belief ---------------------------------------------------------------------------
@_inline_jit
def _value_at(m, keys, offsets, values, pos, t1, s2, c, inc, work):
    """V*(t1, s2, c + e_inc), or NaN if that belief was not enumerated. ``pos``
    ``[S * rank_space]`` int32 maps a key to its place in layer t1 (-1: absent) when the
    caller has loaded that layer into it; an empty ``pos`` means binary search instead."""
    key = _canonical_key(m, s2, c, inc, work)
    if key < 0:
        return np.nan
    lo = offsets[t1]
    if pos.shape[0] > 0:
        k = pos[key]
        return values[lo + k] if k >= 0 else np.nan
    k = _search(keys, lo, offsets[t1 + 1], key)
    return values[k] if k >= 0 else np.nan


@_inline_jit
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


@_core_jit
def _q_at(m, keys, offsets, values, pos, t, s, c, work, q, p):
    q[:, :] = np.nan
    last = t + 1 == m.horizon
    end = _is_episode_end(m, t)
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


@_jit
def q_at(m, keys, offsets, values, t, s, c, work, q):
    """Fill ``q`` ``[2, A]`` with the exact Q of every (query, action) pair at the belief
    ``(t, s, c)`` (``c`` in any order; NaN where unavailable: unavailable actions, and the
    no-query row in regular RL). Returns the number of failed look-ups (0 unless the belief
    is not reachable from the prior)."""
    return _q_at(m, keys, offsets, values, _NO_POS, t, s, c, work, q, np.empty(m.num_levels))


@_core_jit
def _choose(q, num_actions_s):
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


@_core_jit
def choose(q, num_actions_s):
    """``(i, a, V)``: the maximum ``V`` of ``q`` ``[2, A]`` and the first pair within the tie
    tolerance of it, no-query (i = 0) before query, then the lowest action."""
    return _choose(q, num_actions_s)


# --- backward induction -------------------------------------------------------------------
@_core_jit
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
            missing += _q_at(m, keys, offsets, values, pos, t, s, c, work, q, p)
            values[idx] = _choose(q, m.num_actions[s])[2]
    return missing


@_jit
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


@_core_jit
def _decisions_core(m, keys, offsets, values, t, query, action, counts, work, q, p):
    lo = offsets[t]
    for k in range(query.shape[0]):
        s = keys[lo + k] // m.rank_space
        unrank_counts(keys[lo + k] % m.rank_space, m.binom, m.max_total, counts[k])
        _q_at(m, keys, offsets, values, _NO_POS, t, s, counts[k], work, q, p)
        i, a, _ = _choose(q, m.num_actions[s])
        query[k] = i
        action[k] = a


@_jit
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


# --- forward evaluation -------------------------------------------------------------------
@_core_jit
def _forward_step(m, keys, offsets, values, true_rewards, true_probs, t, cur_k, cur_p, nxt_k, nxt_p, totals,
                  c, work, q, p):
    """One step of the forward pass from the distribution ``cur_k``/``cur_p``: adds the
    step's expected return, discounted return and queries to ``totals`` ``[3]`` (the caller
    scales the discounted one) and returns how many successor entries it wrote."""
    end = _is_episode_end(m, t)
    K = m.num_levels
    missing = 0
    n = 0
    for idx in range(cur_k.shape[0]):
        pr = cur_p[idx]
        s = cur_k[idx] // m.rank_space
        unrank_counts(cur_k[idx] % m.rank_space, m.binom, m.max_total, c)
        missing += _q_at(m, keys, offsets, values, _NO_POS, t, s, c, work, q, p)
        i, a, _ = _choose(q, m.num_actions[s])
        paid = i == 1 and not m.regular_rl
        r = true_rewards[s, a] - (m.cost if paid else 0.0)
        totals[0] += pr * r
        if paid:
            totals[1] += pr
        if t + 1 == m.horizon:
            continue
        j = m.pair_slot[s, a]
        seen = j >= 0 and (i == 1 or m.regular_rl)
        nsucc = 1 if end else m.succ_n[s, a]
        for k in range(nsucc):
            s2 = m.start_state if end else m.succ_s[s, a, k]
            ps = pr * (1.0 if end else m.succ_p[s, a, k])
            base = s2 * m.rank_space
            if seen:
                for lv in range(K):
                    c[K * j + lv] += 1
                    nxt_k[n] = base + rank_counts(c, m.binom, m.max_total)
                    nxt_p[n] = ps * true_probs[s, a, lv]
                    c[K * j + lv] -= 1
                    n += 1
            else:
                nxt_k[n] = base + rank_counts(c, m.binom, m.max_total)
                nxt_p[n] = ps
                n += 1
    totals[2] += missing
    return n


@_jit
def forward(m, keys, offsets, values, true_rewards, true_probs, max_actions):
    """Exact expectation of the Bayes policy's run on a problem whose expected rewards are
    ``true_rewards`` ``[S, A]`` and whose counted pairs show their levels with probabilities
    ``true_probs`` ``[S, A, K]`` (in the kernel's level order; the transitions are the known
    ones): the distribution over actual (not canonical) beliefs is pushed forward step by
    step; nothing is sampled.

    Returns ``(expected return, expected discounted return, expected queries,
    query probability per step [T], failed look-ups)``. The return is undiscounted, as a run
    reports it; a query costs ``cost`` (0 in regular RL, where no step counts as a query).
    """
    d = m.prior.shape[0] * m.num_levels
    T = m.horizon
    c = np.zeros(d, dtype=np.int64)
    work = np.zeros(d, dtype=np.int64)
    q = np.empty((2, max_actions))
    p = np.empty(m.num_levels)
    cur_k = np.array([m.start_state * m.rank_space], dtype=np.int64)
    cur_p = np.ones(1)
    max_succ = 1
    for s in range(m.succ_n.shape[0]):
        for a in range(m.num_actions[s]):
            max_succ = max(max_succ, m.succ_n[s, a])
    ret, dret, queries, missing = 0.0, 0.0, 0.0, 0.0
    qprob = np.zeros(T)
    disc = 1.0
    totals = np.zeros(3)
    for t in range(T):
        cap = cur_k.shape[0] * max_succ * max(2, m.num_levels)
        nxt_k = np.empty(cap, dtype=np.int64)
        nxt_p = np.empty(cap)
        totals[:] = 0.0
        n = _forward_step(m, keys, offsets, values, true_rewards, true_probs, t, cur_k, cur_p, nxt_k, nxt_p,
                          totals, c, work, q, p)
        ret += totals[0]
        dret += disc * totals[0]
        queries += totals[1]
        qprob[t] = totals[1]
        missing += totals[2]
        disc *= m.discount
        if t + 1 == T:
            break
        # Merge equal beliefs, in increasing key order (so the sums do not depend on how the
        # entries arrived), and drop outcomes of probability zero (means of exactly 0 or 1).
        uniq = _sorted_unique(nxt_k[:n])
        merged = np.zeros(uniq.shape[0])
        for k in range(n):
            merged[_search(uniq, 0, uniq.shape[0], nxt_k[k])] += nxt_p[k]
        keep = merged > 0.0
        cur_k = uniq[keep]
        cur_p = merged[keep]
    return ret, dret, queries, qprob, int(missing)
