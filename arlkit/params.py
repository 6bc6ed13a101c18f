"""Validated attrs fields for configuration classes.

Every configurable component (environment, belief, agent, planner part) is an attrs
class whose fields are declared with :func:`param`. A field carries its help text and
constraint in its metadata, so that the spec parser, ``arlkit plugins`` and the error
messages all read one source of truth.
"""

from __future__ import annotations

import math
import reprlib
from typing import Any, Sequence

import attrs
import numpy as np
from attrs import validators

from arlkit.errors import ConfigError

__all__ = ["param", "config_fields", "shown", "REQUIRED"]

#: The default of a field that must be given (``param(REQUIRED, ..., kind=...)``).
REQUIRED = attrs.NOTHING

#: How deep each list kind nests: ``"floats2"`` is a list of lists of numbers (a ragged
#: per-state, per-action table in a problem file), ``"floats3"`` a list of lists of lists.
_LIST_DEPTH = {"floats": 1, "ints": 1, "floats2": 2, "floats3": 3}

_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlong = 40
_REPR.maxlevel = 3
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = 6


def shown(value) -> str:
    """A value as an error message quotes it: short (a 5000-digit number, a long string or a
    big nested list is abbreviated) and always one line."""
    try:
        text = _REPR.repr(value)
    except ValueError:  # an int beyond Python's int-to-string limit (4300 digits)
        return f"an integer of about {int(value.bit_length() * math.log10(2))} digits"
    except RecursionError:
        return f"a deeply nested {type(value).__name__}"
    return text.replace("\n", "\\n").replace("\r", "\\r")


def _constraint_text(kind: type | str, ge=None, gt=None, le=None, lt=None, choices=None, in_spec=True) -> str:
    if choices is not None:
        return "one of " + ", ".join(repr(c) if not isinstance(c, str) else c for c in choices)
    sep = " (separated by ';')" if in_spec else ""
    noun = {int: "an integer", float: "a number", bool: "true or false", str: "a string",
            "floats": f"a list of numbers{sep}", "ints": f"a list of integers{sep}",
            "floats2": "a list of lists of numbers", "floats3": "a list of lists of lists of numbers",
            }.get(kind, str(kind))
    bounds = []
    if ge is not None:
        bounds.append(f">= {ge}")
    if gt is not None:
        bounds.append(f"> {gt}")
    if le is not None:
        bounds.append(f"<= {le}")
    if lt is not None:
        bounds.append(f"< {lt}")
    if bounds:
        what = "each entry " if kind in _LIST_DEPTH else ""
        return f"{noun}, {what}" + " and ".join(bounds)
    return noun


def _finite(v) -> bool:
    try:
        return math.isfinite(v)
    except OverflowError:  # an int too large for a float
        return False


def _is_finite(instance, attribute, value):
    """An attrs validator: a finite number (attrs has none for NaN and infinity)."""
    if not _finite(value):
        raise ValueError(f"'{attribute.name}' must be finite, got {value!r}")


def _leaves(value, depth: int):
    """``(index text, leaf)`` for every entry ``depth`` lists deep, or ``(index, bad)`` at the
    first place the nesting is wrong (a number where a list belongs, or the reverse)."""
    stack = [("", value, depth)]
    while stack:
        where, v, d = stack.pop()
        if d == 0:
            yield where, v, not isinstance(v, (list, tuple))
        elif not isinstance(v, (list, tuple)):
            yield where, v, False
        else:
            stack.extend((f"{where}[{i}]", x, d - 1) for i, x in reversed(list(enumerate(v))))


def _number(kind, ge, gt, le, lt):
    """The attrs validator of one number of ``kind`` (an entry of a list kind): its type (a
    bool is not a number here), finiteness for floats, then the bounds."""
    checks = []
    if kind in (int, "ints"):
        checks += [validators.instance_of(int), validators.not_(validators.instance_of(bool))]
    else:
        checks += [validators.instance_of((int, float)), validators.not_(validators.instance_of(bool)), _is_finite]
    for bound, check in ((ge, validators.ge), (gt, validators.gt), (le, validators.le), (lt, validators.lt)):
        if bound is not None:
            checks.append(check(bound))
    return validators.and_(*checks)


def _nested(member, depth: int):
    """A non-empty tuple (the converter's form of a list) whose entries, ``depth`` lists deep,
    pass ``member`` (which rejects a list where a number belongs); inner lists may be empty."""
    inner = member
    for _ in range(depth - 1):
        inner = validators.deep_iterable(member_validator=inner,
                                         iterable_validator=validators.instance_of((list, tuple)))
    return validators.deep_iterable(member_validator=inner,
                                    iterable_validator=validators.and_(validators.instance_of(tuple),
                                                                       validators.min_len(1)))


def _attrs_validator(kind, ge, gt, le, lt, choices):
    """The field's check, composed of attrs' own validators."""
    if choices is not None:
        return validators.in_(choices)
    if kind in (bool, str):
        return validators.instance_of(kind)
    if kind in (int, float):
        return _number(kind, ge, gt, le, lt)
    if kind in _LIST_DEPTH:
        return _nested(_number(kind, ge, gt, le, lt), _LIST_DEPTH[kind])
    return None  # any other kind is not checked


#: What attrs' validators raise for a bad value; formatting their own message can also fail
#: (a 5000-digit int, a deeply nested list), which rejects the value all the same.
_REJECTED = (TypeError, ValueError, OverflowError, RecursionError)


def _make_validator(kind, ge, gt, le, lt, choices, optional):
    """attrs' validators for the field, behind one error message: ``owner: name must be
    <the allowed values>, got <the value>`` (with the first bad entry's index in a nested
    list), a :class:`ConfigError` instead of attrs' TypeError or ValueError."""
    check = _attrs_validator(kind, ge, gt, le, lt, choices)
    if check is None:
        return None
    if optional:
        check = validators.optional(check)
    member = _number(kind, ge, gt, le, lt) if kind in _LIST_DEPTH else None

    def validator(instance, attribute, value):
        try:
            check(instance, attribute, value)
            return
        except _REJECTED:
            pass
        owner = getattr(type(instance), "component_name", type(instance).__name__)
        allowed = attribute.metadata.get("constraint", "")
        where = ""
        if kind in ("floats", "ints") and isinstance(value, tuple) and len(value) == 1:
            value = value[0]  # quoted as the number it was written as, not as (x,)
        elif kind in ("floats2", "floats3") and isinstance(value, tuple) and value:
            for index, leaf, is_leaf in _leaves(value, _LIST_DEPTH[kind]):
                if not is_leaf or not _passes(member, instance, attribute, leaf):
                    value, where = leaf, f" at {attribute.name}{index}"
                    break
        raise ConfigError(f"{owner}: {attribute.name} must be {allowed}, got {shown(value)}{where}")

    return validator


def _passes(check, instance, attribute, value) -> bool:
    try:
        check(instance, attribute, value)
    except _REJECTED:
        return False
    return True


def _plain(value):
    """A numpy scalar (``np.int64(4)`` from a sweep, say) as the Python scalar it holds."""
    return value.item() if isinstance(value, np.generic) else value


def _as_float(v):
    """An int entry of a float field as a float (a bool, or an int too large for a float, is
    left for the validator to reject)."""
    v = _plain(v)
    if isinstance(v, int) and not isinstance(v, bool):
        try:
            return float(v)
        except OverflowError:
            return v
    return v


def _nested_tuple(value, depth: int, leaf):
    if depth == 0:
        return leaf(value)
    if isinstance(value, (list, tuple)):
        return tuple(_nested_tuple(v, depth - 1, leaf) for v in value)
    return value


def _converter(kind, optional):
    def convert(value):
        if value is None and optional:
            return None
        value = _plain(value)
        if kind == float:
            return _as_float(value)
        if kind in ("floats", "ints") and isinstance(value, (int, float)) and not isinstance(value, bool):
            value = (value,)  # one number is a list of one (a scalar prior from Python, say)
        if kind in _LIST_DEPTH and isinstance(value, (list, tuple)):
            leaf = _plain if kind == "ints" else _as_float
            return _nested_tuple(value, _LIST_DEPTH[kind], leaf)
        if isinstance(value, (list, tuple)):
            return type(value)(_plain(v) for v in value)
        return value

    return convert


def param(
    default: Any,
    help: str,
    *,
    kind: type | str | None = None,
    ge=None,
    gt=None,
    le=None,
    lt=None,
    choices: Sequence | None = None,
    optional: bool = False,
    written_in: str = "spec",
    why: str | None = None,
):
    """A validated configuration field.

    ``kind`` is ``int``, ``float``, ``bool``, ``str``, ``"floats"`` or ``"ints"`` (tuples
    written ``0.2;0.8`` in a spec), or ``"floats2"``/``"floats3"`` (lists of lists of
    numbers, nested two or three deep, as problem files hold them), inferred from the
    default when omitted. Bounds (``ge``/``gt``/``le``/``lt``, on each entry of a list
    kind) and ``choices`` produce an error that names the field and the allowed range.
    ``optional`` admits ``None`` (written ``auto`` in a spec). ``written_in="file"`` words
    the allowed range for a field of a TOML/JSON file instead of a spec (lists are lists,
    not ``;``-separated, and ``None`` is a field left out). A ``default`` of
    :data:`REQUIRED` makes the field one that must be given (give ``kind`` then). ``why``
    says why a bound is there; the error message quotes it.
    """
    if kind is None:
        if default is REQUIRED:
            raise TypeError("param(REQUIRED, ...) needs kind=")
        kind = type(default) if default is not None else str
        if kind is tuple:
            kind = "floats"
    if written_in not in ("spec", "file"):
        raise ValueError(f"written_in must be 'spec' or 'file', got {written_in!r}")
    constraint = _constraint_text(kind, ge, gt, le, lt, choices, in_spec=written_in == "spec")
    if optional:
        constraint += " (or auto)" if written_in == "spec" else " (or leave it out)"
    if why:
        constraint += f" ({why})"
    return attrs.field(
        default=default,
        converter=_converter(kind, optional),
        validator=_make_validator(kind, ge, gt, le, lt, choices, optional),
        metadata={"help": help, "kind": kind, "constraint": constraint, "optional": optional,
                  "choices": choices},
    )


def config_fields(cls) -> tuple[attrs.Attribute, ...]:
    """The user-settable fields of a configuration class (those declared with :func:`param`)."""
    return tuple(a for a in attrs.fields(cls) if "help" in a.metadata)
