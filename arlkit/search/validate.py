"""Type-check a planner's part kernels when it is composed, before any search runs.

Each kernel is compiled for the exact argument types the search kernel passes it (numba
type inference, no call), and its return type is checked. A kernel that is not compiled
(``@kernel_jit`` missing), takes other arguments or returns the wrong kind of value ends
in one :class:`arlkit.errors.ConfigError` line naming the plugin, the part and the
expected signature, instead of a numba traceback from deep inside the composed kernel.
With ``NUMBA_DISABLE_JIT=1`` only the number of arguments is checked.
"""

from __future__ import annotations

import inspect
import os
import re

import numba as nb
import numpy as np
from numba.core import types as nbt
from numba.core.dispatcher import Dispatcher

from arlkit.errors import ConfigError
from arlkit.search import kernel as K
from arlkit.search.slots import KERNEL_SLOTS
from arlkit.search.tree import SearchTree

__all__ = ["SIGNATURES", "BELIEF_SIGNATURES", "validate_kernel", "probe_types", "belief_probe_types"]

#: kernel name -> (argument names and types as documented, what it must return), from the one
#: declaration of the slots (:data:`arlkit.search.slots.KERNEL_SLOTS`).
SIGNATURES = {s.name: (s.signature, s.returns) for s in KERNEL_SLOTS}

#: The signatures of the kernels of a part whose kernels tuple sets ``wants_belief=True``.
BELIEF_SIGNATURES = {s.name: (s.belief_signature(), s.returns) for s in KERNEL_SLOTS if s.belief_args}

_probe_cache: dict[str, tuple] = {}
_belief_probe_cache: dict[str, tuple] = {}


def belief_probe_types() -> dict[str, tuple]:
    """The numba argument types the search kernel passes each kernel that opted in to the belief."""
    if _belief_probe_cache:
        return _belief_probe_cache
    S, A = 1, 2
    # the view's type is the same for every belief kind (arlkit.search.belief_model.belief_view)
    rewards = K.BetaRewardArrays(np.ones((S, A)), np.ones((S, A)), np.zeros((S, A), dtype=np.bool_), np.zeros((S, A)),
                                 np.ones((S, A)), np.zeros((S, A)))
    transitions = K.TransitionArrays(np.ones((S, A, S)), np.zeros((S, A), dtype=np.bool_), np.ones((S, A, S)),
                                     np.ones((S, A)))
    view = nb.typeof(K.belief_view(K.BeliefArrays(rewards, transitions), 0.0))
    base = probe_types()
    _belief_probe_cache.update({
        "ready": base["ready"] + (nbt.int64, view),
        "select": base["select"] + (view,),
        "choose": base["choose"] + (view,),
    })
    return _belief_probe_cache


def probe_types() -> dict[str, tuple]:
    """The numba argument types the search kernel passes each part kernel."""
    if _probe_cache:
        return _probe_cache
    tree = nb.typeof(SearchTree(2, capacity=2).arrays)
    path = nb.typeof(K.new_path_scratch(1))
    i64, f64, b = nbt.int64, nbt.float64, nbt.boolean
    vec, mat, cube = nbt.float64[::1], nbt.float64[:, ::1], nbt.float64[:, :, ::1]
    _probe_cache.update({
        "ready": (i64, i64, i64, i64, vec),
        "select": (tree, i64, i64, i64, i64, i64, i64, mat, vec),
        "backup": (tree, path, i64, f64, f64, vec),
        "prepare": (cube, mat, vec),
        "begin": (cube, mat, vec),
        "choose": (cube, vec, i64, i64),
        "learn": (cube, vec, i64, i64, f64, i64, b, i64),
    })
    return _probe_cache


def _returns_ok(slot: str, ret) -> bool:
    want = SIGNATURES[slot][1]  # the same with or without the belief
    if want == "nothing":
        return True
    if want == "int":
        return isinstance(ret, nbt.Integer) and ret != nbt.boolean
    if want == "(int, int)":
        return isinstance(ret, (nbt.UniTuple, nbt.Tuple)) and len(ret) == 2 and all(
            isinstance(t, nbt.Integer) and t != nbt.boolean for t in ret)
    return False


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _first_line(err: BaseException) -> str:
    lines = [ln.strip() for ln in _ANSI.sub("", str(err)).splitlines() if ln.strip()]
    skip = ("Failed in nopython mode pipeline", "Failed in object mode pipeline", "During:", "File ", "^", ">>>")
    useful = [ln for ln in lines if not ln.startswith(skip)]
    text = (useful or lines or [type(err).__name__])[0]
    return text if len(text) <= 160 else text[:157] + "..."


def validate_kernel(fn, slot: str, *, kind: str, part: str, plugin: str, belief: bool = False) -> None:
    """Raise :class:`ConfigError` unless ``fn`` is a compiled kernel that accepts the
    argument types ``slot`` receives (with ``belief``, those of :data:`BELIEF_SIGNATURES`:
    its part set ``wants_belief=True``) and returns what it must."""
    signatures, probes = (BELIEF_SIGNATURES, belief_probe_types()) if belief else (SIGNATURES, probe_types())
    signature, returns = signatures[slot]
    where = f"{kind} {part!r} (plugin {plugin!r}): its {slot} kernel"
    expected = f"expected {signature} -> {returns}"
    if belief:
        expected += " (its part set wants_belief=True)"
    py = getattr(fn, "py_func", fn)
    if not callable(py):
        raise ConfigError(f"{where} is {fn!r}, not a function; {expected}")
    want_n = len(probes[slot])
    try:
        params = list(inspect.signature(py).parameters.values())
    except (TypeError, ValueError):  # no introspectable signature: numba's check below still runs
        params = None
    if params is not None:
        positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
        if len(positional) != want_n and not any(p.kind == p.VAR_POSITIONAL for p in params):
            hint = ""
            if not belief and slot in BELIEF_SIGNATURES and len(positional) == len(belief_probe_types()[slot]):
                hint = " (a kernel that takes the belief needs wants_belief=True in its part's kernels tuple)"
            raise ConfigError(f"{where} takes {len(positional)} arguments, not {want_n}; {expected}{hint}")
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return
    if not isinstance(fn, Dispatcher):
        raise ConfigError(f"{where} is not compiled: decorate it with @arlkit.search.parts.kernel_jit; {expected}")
    args = probes[slot]
    try:
        fn.compile(args)
    except Exception as err:  # numba's typing errors are many classes with long messages
        if belief and "setitem(readonly array" in _ANSI.sub("", str(err)):
            raise ConfigError(f"{where} writes into the belief it is shown (BeliefView's arrays are read-only); "
                              f"{expected}") from None
        raise ConfigError(f"{where} does not compile for the arguments it gets ({_first_line(err)}); "
                          f"{expected}") from None
    ret = [s.return_type for s in fn.nopython_signatures if tuple(s.args) == tuple(args)]
    if ret and not _returns_ok(slot, ret[0]):
        raise ConfigError(f"{where} returns {ret[0]}; {expected}")
