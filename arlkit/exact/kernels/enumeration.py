"""The reachable belief states, layer by layer: each layer's successor keys."""

from __future__ import annotations

import numpy as np

from arlkit.exact.kernels.base import core_jit, jit
from arlkit.exact.kernels.counts import canonical_key, is_episode_end, merge_unique, sorted_unique, unrank_counts

__all__ = ["expand_layer", "expand_layer_dense"]


@core_jit
def _successor_keys(m, s, c, t, end, buf, n, work):
    """Append to ``buf`` (from ``n``) the canonical key of every belief reachable in one step
    from ``(t, s, c)`` under any decision; returns the new ``n``."""
    for a in range(m.num_actions[s]):
        j = m.pair_slot[s, a]
        nsucc = 1 if end else m.succ_n[s, a]
        for k in range(nsucc):
            s2 = m.start_state if end else m.succ_s[s, a, k]
            if j < 0 or not m.regular_rl:  # the counts stay as they are
                buf[n] = canonical_key(m, s2, c, -1, work)
                n += 1
            if j >= 0:  # the reward was observed (a query, or regular RL): one belief per level
                K = m.num_levels
                for lv in range(K):
                    buf[n + lv] = canonical_key(m, s2, c, K * j + lv, work)
                n += K
    return n


@core_jit
def _candidates_core(m, keys, first, t, buf, max_out, c, work):
    """Fill ``buf`` with the successor keys of ``keys[first:]`` until it could overflow;
    returns ``(next index to expand, number written)``."""
    end = is_episode_end(m, t)
    n = 0
    idx = first
    while idx < keys.shape[0] and n + max_out <= buf.shape[0]:
        s = keys[idx] // m.rank_space
        unrank_counts(keys[idx] % m.rank_space, m.binom, m.max_total, c)
        n = _successor_keys(m, s, c, t, end, buf, n, work)
        idx += 1
    return idx, n


@jit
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
        out = merge_unique(out, sorted_unique(buf[:n]))
        if idx >= keys.shape[0]:
            return out


@core_jit
def _dense_core(m, keys, first, t, seen, out, n_out, buf, c, work):
    """Append the successor keys of ``keys[first:]`` not yet ``seen`` to ``out`` until it
    could overflow; returns ``(next index to expand, number in out)``."""
    end = is_episode_end(m, t)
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


@jit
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
