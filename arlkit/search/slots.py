"""The planner's kernel slots, declared once: which part kind fills each, its signature, whether
the search loop calls it and whether it may read the belief; and :class:`PartKernels`, the
typed bundle the planner composes from its four parts and hands to the composed kernel.

Everything that names a slot reads it from here: the search loop's part arguments
(:data:`arlkit.search.kernel.PART_ARGS`), the composition-time checks
(:mod:`arlkit.search.validate`, :mod:`arlkit.search.planner`), the composed kernel's belief
switches (:mod:`arlkit.search.composed`) and the slot table of docs/plugins.md
(``scripts/kernel_reference.py``, checked by tests/test_docs.py).
"""

from __future__ import annotations

from typing import Callable, Mapping, NamedTuple

import numpy as np

from arlkit.search.parts import BackupKernels, ExpansionKernels, RolloutKernels, SelectionKernels

__all__ = ["KernelSlot", "KERNEL_SLOTS", "PART_KINDS", "KERNELS_TUPLES", "LOOP_SLOTS", "slots_of", "belief_slot",
           "tuple_shape", "PartKernels", "part_kernels"]


class KernelSlot(NamedTuple):
    """One kernel a part hands the planner."""

    #: the kernel's name: its field in its kind's kernels tuple and in :class:`PartKernels`
    name: str
    #: the part kind whose ``kernels()`` returns it
    kind: str
    #: its arguments as documented (and type-checked, :mod:`arlkit.search.validate`)
    signature: str
    #: what it must return: ``int``, ``(int, int)`` or ``nothing``
    returns: str
    #: whether the compiled search loop calls it (``prepare`` runs once per real step, from Python)
    in_loop: bool = True
    #: the arguments it takes after its own when its part sets ``wants_belief=True`` ("": it cannot)
    belief_args: str = ""
    #: what it does, for the slot table
    role: str = ""

    def belief_signature(self) -> str:
        return f"{self.signature[:-1]}, {self.belief_args})"


KERNEL_SLOTS = (
    KernelSlot("ready", "expansion", "ready(node_visits: int64, depth: int64, remaining: int64, num_children: int64, "
               "params: float64[:])", "int", belief_args="state: int64, belief: BeliefView",
               role="whether the search descends below a node, and through which edges"),
    KernelSlot("select", "selection", "select(tree: TreeArrays, node: int64, depth: int64, max_depth: int64, "
               "num_actions_s: int64, i_lo: int64, i_hi: int64, stats: float64[:, :], params: float64[:])",
               "(int, int)", belief_args="belief: BeliefView", role="the edge (query, action) a simulation follows"),
    KernelSlot("backup", "backup", "backup(tree: TreeArrays, path: PathScratch, depth: int64, leaf_return: float64, "
               "discount: float64, params: float64[:])", "nothing",
               role="the visits and values along a simulation's path"),
    KernelSlot("prepare", "rollout", "prepare(ws: float64[:, :, :], qm: float64[:, :], params: float64[:])",
               "nothing", in_loop=False, role="the rollout's workspace, once per real step"),
    KernelSlot("begin", "rollout", "begin(ws: float64[:, :, :], qm: float64[:, :], params: float64[:])", "nothing",
               role="the rollout's workspace, at the start of every simulation"),
    KernelSlot("choose", "rollout", "choose(ws: float64[:, :, :], params: float64[:], s: int64, "
               "num_actions_s: int64)", "int", belief_args="belief: BeliefView",
               role="a rollout's non-query action"),
    KernelSlot("learn", "rollout", "learn(ws: float64[:, :, :], params: float64[:], s: int64, a: int64, r: float64, "
               "s2: int64, terminal: bool, num_actions_s2: int64)", "nothing",
               role="the rollout policy's update from a simulated step"),
)

#: The part kinds of a planner, in the order their parameter vectors reach the kernel.
PART_KINDS = ("expansion", "selection", "backup", "rollout")

#: What each kind's ``kernels(planner, task)`` returns.
KERNELS_TUPLES: dict[str, type] = {"expansion": ExpansionKernels, "selection": SelectionKernels,
                                   "backup": BackupKernels, "rollout": RolloutKernels}

#: The kernels the compiled search loop takes, in the order its signature ends with them.
LOOP_SLOTS = tuple(s.name for s in KERNEL_SLOTS if s.in_loop)


def slots_of(kind: str) -> tuple[KernelSlot, ...]:
    """The kernel slots a part of ``kind`` fills."""
    return tuple(s for s in KERNEL_SLOTS if s.kind == kind)


def belief_slot(kind: str) -> str | None:
    """The kernel of ``kind`` that a part with ``wants_belief=True`` gets the belief in (None:
    the kind cannot read the belief)."""
    return next((s.name for s in slots_of(kind) if s.belief_args), None)


def tuple_shape(kind: str) -> str:
    """``ExpansionKernels(ready, params, wants_belief=False)``: the kind's tuple as messages show it."""
    cls = KERNELS_TUPLES[kind]
    fields = [f"{f}={cls._field_defaults[f]!r}" if f in cls._field_defaults else f for f in cls._fields]
    return f"{cls.__name__}({', '.join(fields)})"


#: A planner's four parts as the search consumes them: one kernel per slot (its fields are
#: :data:`KERNEL_SLOTS`' names, in order), then ``params`` (the parts' parameter vectors in
#: :data:`PART_KINDS` order), ``planes`` and ``learn_unobserved`` (the rollout's) and
#: ``wants_belief`` (the slots that read the belief).
PartKernels = NamedTuple("PartKernels", [*((s.name, Callable) for s in KERNEL_SLOTS),
                                         ("params", tuple), ("planes", int), ("learn_unobserved", bool),
                                         ("wants_belief", frozenset)])
PartKernels.__module__ = __name__


def part_kernels(by_kind: Mapping[str, NamedTuple]) -> PartKernels:
    """The :class:`PartKernels` of each kind's checked kernels tuple (``{"expansion": ExpansionKernels(...), ...}``)."""
    fns = {s.name: getattr(by_kind[s.kind], s.name) for s in KERNEL_SLOTS}
    rollout = by_kind["rollout"]
    wants = frozenset(s.name for s in KERNEL_SLOTS if s.belief_args and by_kind[s.kind].wants_belief)
    return PartKernels(**fns, params=tuple(np.ascontiguousarray(by_kind[k].params, dtype=np.float64)
                                           for k in PART_KINDS),
                       planes=int(rollout.planes), learn_unobserved=bool(rollout.learn_unobserved), wants_belief=wants)
