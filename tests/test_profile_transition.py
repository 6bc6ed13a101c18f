"""The phase profile of benchmarks/profile_transition.py (docs/speed.md, "Where a transition's
time goes")."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


@pytest.mark.slow  # a benchmark script's check: compiles the instrumented copy of the search twice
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
