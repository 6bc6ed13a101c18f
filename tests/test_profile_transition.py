"""The kernels' inlined uniform draw (``arlkit.search.parts.uniform``) and the phase profile
of benchmarks/profile_transition.py (docs/speed.md, "Where a transition's time goes")."""

from __future__ import annotations

import sys
from pathlib import Path

import numba as nb
import numpy as np

from arlkit.search.parts import uniform

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


@nb.njit(cache=False)
def _draws(seed, n, pattern):
    """``n`` draws after seeding, each through ``uniform()`` where ``pattern[i % len]`` is 1
    and through ``np.random.random()`` where it is 0."""
    np.random.seed(seed)
    out = np.empty(n)
    for i in range(n):
        out[i] = uniform() if pattern[i % pattern.shape[0]] else np.random.random()
    return out


def test_uniform_draws_numbas_stream_bit_for_bit():
    """The compiled ``uniform()`` reads and advances the same state as ``np.random.random()``:
    any interleaving of the two gives numba's own sequence, across the generator's refills
    (624 words, 312 draws) and for several seeds."""
    n = 2000
    for seed in (0, 1, 12345):
        reference = _draws(seed, n, np.zeros(1, dtype=np.int64))
        for pattern in ([1], [1, 0], [0, 0, 1], [1, 1, 0, 1, 0]):
            got = _draws(seed, n, np.array(pattern, dtype=np.int64))
            assert np.array_equal(got, reference), (seed, pattern)
    assert not np.array_equal(_draws(0, 10, np.ones(1, dtype=np.int64)), _draws(1, 10, np.ones(1, dtype=np.int64)))


def test_uniform_is_numpys_draw_without_the_jit():
    np.random.seed(7)
    expected = np.random.random(5)
    np.random.seed(7)
    assert np.array_equal([uniform() for _ in range(5)], expected)


def test_profiled_copy_builds_the_kernels_tree_and_counts_every_step():
    """The instrumented copy of the search loop searches exactly as the kernel (the same tree
    bit for bit: it is the kernel's simulations that it times), and its counts add up: every
    simulated transition is a tree step or a rollout step, every simulation made one node at
    most, and every phase took some time."""
    from profile_transition import (BACKUP, C_NEW_NODES, C_ROLLOUT_STEPS, C_SIMS, C_TREE_STEPS, DESCENT,
                                    ROLLOUT_PHASE, T_DRAW, T_LOOKUP, T_SELECT, capture, replay, same_tree, _compile)

    for spec in ("bamcp:sims={sims}", "bamcp++:sims={sims}"):
        cap = capture("late-fork:n=2", 3, None, spec)
        reference, transitions, _ = replay(cap, 500, seed=3)
        profiled = _compile(cap["agent"])
        for fine in (False, True):
            cycles, counts = np.zeros(12, np.int64), np.zeros(8, np.int64)
            tree, got, _ = replay(cap, 500, 3, profiled, (cycles, counts, fine))
            assert same_tree(tree, reference) and got == transitions, (spec, fine)
            assert counts[C_SIMS] == 500
            assert counts[C_TREE_STEPS] + counts[C_ROLLOUT_STEPS] == transitions
            assert counts[C_NEW_NODES] == tree.num_nodes - 1 <= 500
            assert cycles[DESCENT] > 0 and cycles[ROLLOUT_PHASE] > 0 and cycles[BACKUP] > 0
            assert (cycles[T_SELECT] > 0 and cycles[T_DRAW] > 0 and cycles[T_LOOKUP] > 0) == fine
        other, _, _ = replay(cap, 500, seed=4)
        assert not same_tree(other, reference)  # the comparison can fail
