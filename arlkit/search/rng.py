"""The kernel RNG's uniform draw, emitted in place (issue 25, item 4).

``uniform()`` is ``np.random.random()``: the same thread-local MT19937 state numba keeps for
``np.random`` and the same two 32-bit words per double, so the stream is the same number for
number and code may mix the two freely (``tests/test_search.py`` checks it). numba compiles
``np.random.random()`` as a function that the loop calls on every draw (about 130
instructions, 44-63 % of a simulated transition's, docs/speed.md); this is an intrinsic, so
its code is emitted into the caller, and the thread-state getter is declared ``speculatable``
as well as numba's own ``readnone nounwind``, so that LLVM hoists it out of the loops.

It must stay an intrinsic called directly: wrapped in an ``@overload(..., inline="always")``
(numba's IR inliner), it was inlined wrongly into functions that are themselves inlined
(``sim_step`` into a loop): the second draw of a pair in a simulation no longer saw the
first's counts (``test_marginalised_transitions_match_the_dirichlet_predictive``). Without
the JIT it is ``np.random.random()`` itself.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.cpython.randomimpl import get_next_double, get_state_ptr
from numba.extending import intrinsic

__all__ = ["uniform"]


@intrinsic
def _uniform_in_place(typingctx):
    def codegen(context, builder, signature, args):
        state = get_state_ptr(context, builder, "np")  # numba's getter, declared readnone nounwind
        set.add(state.callee.attributes, "speculatable")  # llvmlite does not list it; LLVM knows it
        return get_next_double(context, builder, state)
    return types.float64(), codegen


def _uniform_python() -> float:
    """A uniform number in [0, 1) from the kernel RNG: without the JIT, ``np.random.random()``."""
    return np.random.random()


#: A uniform number in [0, 1) from the kernel RNG (``np.random.random()``), drawn in place in
#: compiled code (an intrinsic: numba's IR inliner is not involved, see the module's note).
uniform = _uniform_python if numba.config.DISABLE_JIT else _uniform_in_place
