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
loop compiled without reference counting (``core_jit``, :mod:`.base`), whose helpers are inlined, as in
:mod:`arlkit.search.kernel`: the model is a tuple of a dozen arrays, and counting references
to each at every helper call cost more than the arithmetic.
"""

from arlkit.exact.kernels.base import TIE_TOLERANCE, KernelModel
from arlkit.exact.kernels.counts import canonicalise, rank_counts, unrank_counts
from arlkit.exact.kernels.enumeration import expand_layer, expand_layer_dense
from arlkit.exact.kernels.forward import forward
from arlkit.exact.kernels.values import backward, choose, layer_decisions, q_at

__all__ = ["KernelModel", "rank_counts", "unrank_counts", "canonicalise", "expand_layer", "expand_layer_dense",
           "backward", "q_at", "choose", "forward", "layer_decisions", "TIE_TOLERANCE"]
