"""What every kernel module of the exact solver shares: the problem as the kernels see it
(:class:`KernelModel`), the three ways a kernel is compiled, and the tie tolerance."""


from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

__all__ = ["KernelModel", "TIE_TOLERANCE", "NO_POSITIONS", "jit", "core_jit", "inline_jit"]

#: A kernel that allocates (numba manages its arrays).
jit = nb.njit(cache=True, nogil=True)
#: A core loop, compiled without reference counting (it allocates nothing).
core_jit = nb.njit(cache=True, nogil=True, _nrt=False)
#: A helper inlined into the core loops that call it.
inline_jit = nb.njit(cache=True, nogil=True, _nrt=False, inline="always")

#: Two Q-values within ``TIE_TOLERANCE * max(1, |V|)`` are a tie. Ties go to no-query before
#: query, then to the lowest action, so that the policy is a function of the belief and
#: rounding noise (about 1e-15 here) never decides.
TIE_TOLERANCE = 1e-9

#: "No position table": look-ups binary-search the sorted keys instead.
NO_POSITIONS = np.empty(0, dtype=np.int32)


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
