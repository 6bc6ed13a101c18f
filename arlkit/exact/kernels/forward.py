"""The exact forward evaluation of the Bayes policy on true means."""

from __future__ import annotations

import numpy as np

from arlkit.exact.kernels.base import NO_POSITIONS, core_jit, jit
from arlkit.exact.kernels.counts import is_episode_end, rank_counts, search_key, sorted_unique, unrank_counts
from arlkit.exact.kernels.values import choose_core, q_at_core

__all__ = ["forward"]


@core_jit
def _forward_step(m, keys, offsets, values, true_rewards, true_probs, t, cur_k, cur_p, nxt_k, nxt_p, totals,
                  c, work, q, p):
    """One step of the forward pass from the distribution ``cur_k``/``cur_p``: adds the
    step's expected return, discounted return and queries to ``totals`` ``[3]`` (the caller
    scales the discounted one) and returns how many successor entries it wrote."""
    end = is_episode_end(m, t)
    K = m.num_levels
    missing = 0
    n = 0
    for idx in range(cur_k.shape[0]):
        pr = cur_p[idx]
        s = cur_k[idx] // m.rank_space
        unrank_counts(cur_k[idx] % m.rank_space, m.binom, m.max_total, c)
        missing += q_at_core(m, keys, offsets, values, NO_POSITIONS, t, s, c, work, q, p)
        i, a, _ = choose_core(q, m.num_actions[s])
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


@jit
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
        uniq = sorted_unique(nxt_k[:n])
        merged = np.zeros(uniq.shape[0])
        for k in range(n):
            merged[search_key(uniq, 0, uniq.shape[0], nxt_k[k])] += nxt_p[k]
        keep = merged > 0.0
        cur_k = uniq[keep]
        cur_p = merged[keep]
    return ret, dret, queries, qprob, int(missing)
