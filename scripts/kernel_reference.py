#!/usr/bin/env python3
"""The planner parts' kernel reference, rendered from the code that declares it, so that no
signature in the docs is copied by hand.

    python scripts/kernel_reference.py            # print the blocks
    python scripts/kernel_reference.py --write    # put them into the docs between their markers
    python scripts/kernel_reference.py --check    # exit 1 with a diff if a block is stale

The sources: :data:`arlkit.search.validate.SIGNATURES` (each kernel's documented arguments and
what it must return: the same table the planner type-checks a part against when it is
composed), :func:`arlkit.search.validate.probe_types` (the numba types the search kernel
passes), the named tuples a part's ``kernels()`` returns (``ExpansionKernels`` and so on) and
the ``IntEnum`` slot names of the built-in parts, all in :mod:`arlkit.search.parts`.

The slots themselves (which kind fills each kernel, whether the loop calls it, whether it may
read the belief) are declared once, in :data:`arlkit.search.slots.KERNEL_SLOTS`; the
``<!-- kernel-slots:start -->`` ... ``:end -->`` block of docs/plugins.md is their table.

Blocks: ``<!-- kernels-KIND:start -->`` ... ``<!-- kernels-KIND:end -->`` (KIND one of
expansion, selection, backup, rollout) hold one kind's signatures in docs/plugins.md;
``<!-- kernel-reference:start -->`` ... ``:end -->`` holds the whole reference in
docs/api/kernels.md. ``tests/test_docs.py`` runs ``--check``, and the MkDocs hook
(``scripts/mkdocs_hooks.py``) fails a strict build when a block is stale.
"""

from __future__ import annotations

import argparse
import difflib
import inspect
import re
import sys
from enum import IntEnum
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = {"plugins": ROOT / "docs" / "plugins.md", "kernels": ROOT / "docs" / "api" / "kernels.md"}
KINDS = ("expansion", "selection", "backup", "rollout")


def _markers(name: str) -> tuple[str, str]:
    return f"<!-- {name}:start -->", f"<!-- {name}:end -->"


def _kernel_tuples() -> dict[str, type]:
    from arlkit.search.slots import KERNELS_TUPLES

    return KERNELS_TUPLES


def _slots_of(kind: str) -> list[str]:
    """The kernel slots of ``kind``, as :data:`arlkit.search.slots.KERNEL_SLOTS` declares them."""
    from arlkit.search.slots import slots_of

    return [s.name for s in slots_of(kind)]


def slots_block() -> list[str]:
    """The table of kernel slots (docs/plugins.md), from :data:`arlkit.search.slots.KERNEL_SLOTS`."""
    from arlkit.search.slots import KERNEL_SLOTS, PART_KINDS, tuple_shape

    lines = ["| kind | returns |", "|---|---|", *(f"| {kind} | `{tuple_shape(kind)}` |" for kind in PART_KINDS), "",
             "Each kernel fills one slot of the search (`arlkit.search.slots.KERNEL_SLOTS`, the one place "
             "the slots are declared; the composed planner holds them as one `arlkit.search.slots.PartKernels`):",
             "", "| slot | filled by | called | with `wants_belief=True` | what it decides |", "|---|---|---|---|---|"]
    for s in KERNEL_SLOTS:
        called = "in the search loop" if s.in_loop else "once per real step, before the search"
        belief = f"also takes `{s.belief_args}`" if s.belief_args else "-"
        lines.append(f"| `{s.name}` | {s.kind} | {called} | {belief} | {s.role} |")
    return lines


def _signature(slot: str) -> str:
    from arlkit.search.validate import SIGNATURES

    args, returns = SIGNATURES[slot]
    return args if returns == "nothing" else f"{args} -> {returns}"


def _belief_signature(slot: str) -> str:
    from arlkit.search.validate import BELIEF_SIGNATURES

    args, returns = BELIEF_SIGNATURES[slot]
    return f"{args} -> {returns}"


def _belief_slots_of(kind: str) -> list[str]:
    """The kernel slots of ``kind`` that take the belief when its part sets ``wants_belief=True``."""
    from arlkit.search.validate import BELIEF_SIGNATURES

    return [s for s in _slots_of(kind) if s in BELIEF_SIGNATURES]


def _tuple_line(kind: str) -> str:
    cls = _kernel_tuples()[kind]
    fields = [f"{f}={cls._field_defaults[f]!r}" if f in cls._field_defaults else f for f in cls._fields]
    return f"`{kind}`'s `kernels(planner, task)` returns `arlkit.search.parts.{cls.__name__}({', '.join(fields)})`."


def kind_block(kind: str) -> list[str]:
    """One kind's kernel signatures (docs/plugins.md)."""
    lines = ["```text", *(_signature(s) for s in _slots_of(kind)), "```", ""]
    belief = _belief_slots_of(kind)
    if belief:
        lines += ["With `wants_belief=True` in the tuple (see [Parts that read the belief](#parts-that-read-the-belief)):",
                  "", "```text", *(_belief_signature(s) for s in belief), "```", ""]
    return lines + [_tuple_line(kind)]


def _doc(obj) -> str:
    """The first paragraph of ``obj``'s docstring on one line, its reST roles as Markdown code."""
    text = (inspect.getdoc(obj) or "").split("\n\n")[0].replace("\n", " ")
    text = re.sub(r":(?:class|func|data|mod|meth):`~?([^`]+)`", r"`\1`", text)
    return text.replace("``", "`")


def _arg_names(slot: str) -> tuple[str, ...]:
    from arlkit.search.validate import SIGNATURES

    return tuple(re.findall(r"(\w+):", SIGNATURES[slot][0]))


def _numba_type(t) -> str:
    name = type(t).__name__
    if name in ("NamedUniTuple", "NamedTuple"):
        return t.instance_class.__name__
    return str(t)


def _fields_table(cls, numba_type) -> list[str]:
    lines = ["| field | numba type |", "|---|---|"]
    for field, t in zip(cls._fields, numba_type.types):
        lines.append(f"| `{field}` | `{t}` |")
    return lines


def _builtin_kernels() -> dict[tuple[str, ...], list[tuple[str, str]]]:
    """The compiled kernels :mod:`arlkit.search.parts` exports, by their argument names:
    {argument names: [(name, first line of its docstring)]}."""
    from arlkit.search import parts

    by_args: dict[tuple[str, ...], list[tuple[str, str]]] = {}
    for name in parts.__all__:
        fn = getattr(parts, name)
        py = getattr(fn, "py_func", None)
        if py is None:
            continue
        by_args.setdefault(tuple(inspect.signature(py).parameters), []).append((name, _doc(py)))
    return by_args


def reference_block() -> list[str]:
    """The whole kernel reference (docs/api/kernels.md)."""
    from arlkit.search import kernel as K
    from arlkit.search import parts
    from arlkit.search.tree import TreeArrays
    from arlkit.search.validate import SIGNATURES, belief_probe_types, probe_types

    probes = probe_types()
    belief_probes = belief_probe_types()
    lines = ["## The kernels of each kind", "",
             "| kind | kernel | signature | numba argument types |", "|---|---|---|---|"]
    for kind in KINDS:
        for slot in _slots_of(kind):
            types = ", ".join(f"`{_numba_type(t)}`" for t in probes[slot])
            lines.append(f"| {kind} | `{slot}` | `{_signature(slot)}` | {types} |")
        for slot in _belief_slots_of(kind):
            types = ", ".join(f"`{_numba_type(t)}`" for t in belief_probes[slot])
            lines.append(f"| {kind} (`wants_belief=True`) | `{slot}` | `{_belief_signature(slot)}` | {types} |")
    lines += ["", "What each part's `kernels(planner, task)` returns:", ""]
    lines += [f"- {_tuple_line(kind)}" for kind in KINDS]
    tree_type = probes["select"][0]
    path_type = probes["backup"][1]
    lines += ["", "## `TreeArrays` (`tree`)", "",
              "The search tree's flat arrays (`arlkit.search.tree.TreeArrays`), as the kernels get them; "
              "per node `[capacity]`, per edge `[capacity, 2, A]` indexed `[node, i, a]`:", "",
              *_fields_table(TreeArrays, tree_type), "",
              "## `PathScratch` (`path`)", "",
              "The simulation's path a backup reads (`arlkit.search.kernel.PathScratch`):", "",
              *_fields_table(K.PathScratch, path_type), "",
              "## `BeliefView` (`belief`)", "",
              "What a part whose kernels tuple sets `wants_belief=True` reads (`arlkit.search.parts.BeliefView`; "
              "every array read-only):", "",
              *_fields_table(K.BeliefView, belief_probes["choose"][-1]), "",
              "## What `ready` returns", "",
              "| constant | value |", "|---|---|"]
    lines += [f"| `{name}` | {getattr(parts, name)} |" for name in ("ROLLOUT", "EXPAND_WITHOUT_QUERIES", "EXPAND")]
    lines += ["", "## Parameter slots of the built-in parts", "",
              "Each built-in part names the slots of its `params` vector with an `IntEnum`; "
              "`slot_vector(Slots, name=value, ...)` builds the vector by lower-case slot name.", "",
              "| enum | slots | what |", "|---|---|---|"]
    for name in parts.__all__:
        obj = getattr(parts, name)
        if isinstance(obj, type) and issubclass(obj, IntEnum):
            members = ", ".join(f"`{m.name}` = {int(m)}" for m in obj)
            lines.append(f"| `{name}` | {members} | {_doc(obj)} |")
    lines += ["", "## The built-in kernels", "",
              "The compiled kernels `arlkit.search.parts` exports, by the kernel slot whose arguments they take "
              "(a third-party part may reuse any of them):", ""]
    for slot_args, kernels in _builtin_kernels().items():
        slots = [s for s in SIGNATURES if _arg_names(s) == slot_args]
        where = " or ".join(f"`{s}`" for s in slots) or f"helpers (`{', '.join(slot_args)}`)"
        lines.append(f"- {where}:")
        lines += [f"    - `{n}`: {d}" if d else f"    - `{n}`" for n, d in kernels]
    return lines


def blocks() -> list[tuple[Path, str, str, str]]:
    """(page, start marker, end marker, the block's text) for every block."""
    out = []
    for kind in KINDS:
        start, end = _markers(f"kernels-{kind}")
        out.append((PAGES["plugins"], start, end, "\n".join([start, *kind_block(kind), end])))
    start, end = _markers("kernel-slots")
    out.append((PAGES["plugins"], start, end, "\n".join([start, *slots_block(), end])))
    start, end = _markers("kernel-reference")
    out.append((PAGES["kernels"], start, end, "\n".join([start, "", *reference_block(), "", end])))
    return out


def replace_blocks(text: str, page: Path) -> tuple[str, list[str]]:
    """``text`` (the page ``page``) with its blocks regenerated, and a diff per stale block."""
    stale = []
    for path, start, end, want in blocks():
        if path != page:
            continue
        if start not in text or end not in text:
            raise SystemExit(f"kernel_reference: {path.relative_to(ROOT)} has no {start} ... {end} block")
        head, rest = text.split(start, 1)
        old, tail = rest.split(end, 1)
        have = start + old + end
        if have != want:
            stale.append("".join(difflib.unified_diff(have.splitlines(True), want.splitlines(True),
                                                      f"{path.relative_to(ROOT)} (committed)", "from the code")))
        text = head + want + tail
    return text, stale


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--write", action="store_true", help="rewrite the blocks in the pages")
    mode.add_argument("--check", action="store_true", help="exit 1 with a diff if a block is stale")
    a = ap.parse_args(argv)
    if not (a.write or a.check):
        print("\n\n".join(b for *_, b in blocks()))
        return 0
    stale_any = False
    for page in PAGES.values():
        text, stale = replace_blocks(page.read_text(), page)
        if a.check and stale:
            stale_any = True
            print("\n".join(stale))
        if a.write:
            page.write_text(text)
    if stale_any:
        print("kernel_reference: a kernel block of the docs is stale; run python scripts/kernel_reference.py --write")
    return 1 if stale_any else 0


if __name__ == "__main__":
    sys.exit(main())
