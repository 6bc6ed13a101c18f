"""The interface of a planner part: the named tuples a part's ``kernels`` returns, the
decorator its kernels carry, the read-only belief view and the parameter-vector helper. The
signatures each kernel must have are :mod:`arlkit.search.parts`'s docstring."""

from __future__ import annotations

from enum import IntEnum
from typing import Callable, NamedTuple

import numba as nb
import numpy as np

__all__ = [
    "kernel_jit", "inline_jit", "BeliefView", "ExpansionKernels", "SelectionKernels", "BackupKernels", "RolloutKernels",
    "ROLLOUT", "EXPAND_WITHOUT_QUERIES", "EXPAND", "slot_vector",
]


#: The decorator for kernel functions and parts: ``numba.njit`` with on-disk caching and
#: without reference counting. Kernels never allocate, and skipping the atomic reference
#: counts on every array argument makes a call to a part about 3x cheaper (measured:
#: about 60 ns -> 18 ns for a reward draw with five array arguments).
kernel_jit = nb.njit(cache=True, nogil=True, _nrt=False)

#: The decorator for a part's helpers that are inlined into its kernels (``kernel_jit`` with
#: ``inline='always'``): a helper call then costs nothing.
inline_jit = nb.njit(cache=True, nogil=True, _nrt=False, inline="always")

#: What an expansion's ``ready`` returns.
ROLLOUT = 0
EXPAND_WITHOUT_QUERIES = 1
EXPAND = 2


class BeliefView(NamedTuple):
    """What a part that opted in (``wants_belief=True`` on its kernels tuple) reads of the
    root belief, passed as the last argument ``belief`` of its ``ready``, ``select`` or
    ``choose``. Every array is a read-only view (a kernel that writes one does not compile):

    ``mean_reward [S, A]`` each pair's posterior-mean reward given the root belief (the
    kernel's own ``mean_reward`` of either reward layout, :mod:`arlkit.search.belief_model`; it does not move
    with a simulation's simulated draws); ``reward_alpha``, ``reward_beta`` ``[S, A]`` the
    Beta counts of a Beta-Bernoulli belief (``[1, 1]`` placeholders for a categorical one);
    ``reward_level_counts [S, A, K]`` the Dirichlet counts of a categorical belief (a
    ``[1, 1, 1]`` placeholder for Beta-Bernoulli); ``reward_known [S, A]`` (bool: the pair's
    reward law is known, its counts mean nothing); ``transition_counts [S, A, S]`` the
    Dirichlet counts of the transitions; ``query_cost`` (float64, 0 in regular RL)."""

    mean_reward: np.ndarray
    reward_alpha: np.ndarray
    reward_beta: np.ndarray
    reward_level_counts: np.ndarray
    reward_known: np.ndarray
    transition_counts: np.ndarray
    query_cost: float


class ExpansionKernels(NamedTuple):
    ready: Callable
    params: np.ndarray
    #: ``ready`` takes two more arguments, ``state`` (int64, the node's state) and
    #: ``belief`` (:class:`BeliefView`).
    wants_belief: bool = False


class SelectionKernels(NamedTuple):
    select: Callable
    params: np.ndarray
    #: ``select`` takes one more argument, ``belief`` (:class:`BeliefView`).
    wants_belief: bool = False


class BackupKernels(NamedTuple):
    backup: Callable
    params: np.ndarray


class RolloutKernels(NamedTuple):
    prepare: Callable
    begin: Callable
    choose: Callable
    learn: Callable
    params: np.ndarray
    planes: int
    #: Also call ``learn`` on the simulated steps whose reward nobody observed, with the
    #: simulated agent's posterior-mean reward of the pair (given the root belief and the
    #: simulation's own queried draws: information it paid for), in the tree and in the
    #: rollout; and train the real ``Q_M`` on unqueried real steps the same way.
    learn_unobserved: bool = False
    #: ``choose`` takes one more argument, ``belief`` (:class:`BeliefView`).
    wants_belief: bool = False


def slot_vector(slots: type[IntEnum], **values: float) -> np.ndarray:
    """The float64 parameter vector of a part whose slots ``slots`` names, from values by
    (lower-case) slot name: ``slot_vector(UCBSlot, u=3.0, by_depth=0.0)``. Every slot must be given."""
    names = {m.name.lower(): m for m in slots}
    missing = sorted(set(names) - set(values))
    extra = sorted(set(values) - set(names))
    if missing or extra:
        raise TypeError(f"{slots.__name__}: missing slots {missing}, unknown slots {extra}")
    out = np.zeros(len(names))
    for name, value in values.items():
        out[names[name]] = float(value)
    return out


