"""Count vectors and sorted key sets: a count vector's rank and back, its canonical form within
the exchangeable groups, a belief state's key, and the sorted unique key sets of a layer
(numba's ``np.unique`` and ``argsort`` cost seconds to compile; ``np.sort`` less)."""

from __future__ import annotations

import numpy as np

from arlkit.exact.kernels.base import core_jit, inline_jit, jit

__all__ = ["rank_counts", "unrank_counts", "canonicalise", "canonical_key", "is_episode_end", "sorted_unique",
           "merge_unique", "search_key"]


@inline_jit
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


@core_jit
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


@inline_jit
def _tuple_greater(c, i, j, K):
    """Whether pair ``i``'s count tuple is lexicographically greater than pair ``j``'s."""
    for k in range(K):
        if c[K * i + k] != c[K * j + k]:
            return c[K * i + k] > c[K * j + k]
    return False


@inline_jit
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


@inline_jit
def canonical_key(m, s, c, inc, work):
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


@inline_jit
def is_episode_end(m, t):
    return (t + 1) % m.episode_length == 0 or t + 1 == m.horizon




@jit
def sorted_unique(a):
    """The distinct values of ``a`` in increasing order."""
    b = np.sort(a)
    n = 0
    for i in range(b.shape[0]):
        if n == 0 or b[i] != b[n - 1]:
            b[n] = b[i]
            n += 1
    return b[:n]


@jit
def merge_unique(a, b):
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


@inline_jit
def search_key(keys, lo, hi, key):
    """The index of ``key`` in the sorted ``keys[lo:hi]``, or -1."""
    a, b = lo, hi
    while a < b:
        mid = (a + b) >> 1
        if keys[mid] < key:
            a = mid + 1
        else:
            b = mid
    return a if a < hi and keys[a] == key else -1
