"""Validated attrs fields for configuration classes.

Every configurable component (environment, belief, agent, planner part) is an attrs
class whose fields are declared with :func:`param`. A field carries its help text and
constraint in its metadata, so that the spec parser, ``arlkit plugins`` and the error
messages all read one source of truth.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import attrs
import numpy as np

from arlkit.errors import ConfigError

__all__ = ["param", "describe_constraint", "config_fields"]


def _constraint_text(kind: type | str, ge=None, gt=None, le=None, lt=None, choices=None) -> str:
    if choices is not None:
        return "one of " + ", ".join(repr(c) if not isinstance(c, str) else c for c in choices)
    noun = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}.get(kind, str(kind))
    if kind == "floats":
        noun = "a list of numbers (separated by ';')"
    if kind == "ints":
        noun = "a list of integers (separated by ';')"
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
        what = "each entry " if kind in ("floats", "ints") else ""
        return f"{noun}, {what}" + " and ".join(bounds)
    return noun


def _make_validator(kind, ge, gt, le, lt, choices, optional):
    def check_one(v) -> bool:
        if kind in (int, "ints") and (isinstance(v, bool) or not isinstance(v, (int,))):
            return False
        if kind in (float, "floats"):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                return False
        if ge is not None and not v >= ge:
            return False
        if gt is not None and not v > gt:
            return False
        if le is not None and not v <= le:
            return False
        if lt is not None and not v < lt:
            return False
        return True

    def validator(instance, attribute, value):
        if value is None and optional:
            return
        owner = getattr(type(instance), "component_name", type(instance).__name__)
        allowed = attribute.metadata.get("constraint", "")
        bad = False
        if choices is not None:
            bad = value not in choices
        elif kind == bool:
            bad = not isinstance(value, bool)
        elif kind == str:
            bad = not isinstance(value, str)
        elif kind in ("floats", "ints"):
            bad = not isinstance(value, tuple) or len(value) == 0 or not all(check_one(v) for v in value)
        elif kind in (int, float):
            bad = not check_one(value)
        if bad:
            raise ConfigError(f"{owner}: {attribute.name} must be {allowed}, got {value!r}")

    return validator


def _plain(value):
    """A numpy scalar (``np.int64(4)`` from a sweep, say) as the Python scalar it holds."""
    return value.item() if isinstance(value, np.generic) else value


def _converter(kind, optional):
    def convert(value):
        if value is None and optional:
            return None
        value = _plain(value)
        if isinstance(value, (list, tuple)):
            value = type(value)(_plain(v) for v in value)
        if kind == float and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        if kind in ("floats", "ints") and isinstance(value, (list, tuple)):
            return tuple(float(v) if kind == "floats" and isinstance(v, int) and not isinstance(v, bool) else v
                         for v in value)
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
    why: str | None = None,
):
    """A validated configuration field.

    ``kind`` is ``int``, ``float``, ``bool``, ``str``, ``"floats"`` or ``"ints"`` (tuples
    written ``0.2;0.8`` in a spec), inferred from the default when omitted. Bounds
    (``ge``/``gt``/``le``/``lt``) and ``choices`` produce an error that names the field and
    the allowed range. ``optional`` admits ``None`` (written ``auto`` in a spec). ``why``
    says why a bound is there; the error message quotes it.
    """
    if kind is None:
        kind = type(default) if default is not None else str
        if kind is tuple:
            kind = "floats"
    constraint = _constraint_text(kind, ge, gt, le, lt, choices)
    if optional:
        constraint += " (or auto)"
    if why:
        constraint += f" ({why})"
    return attrs.field(
        default=default,
        converter=_converter(kind, optional),
        validator=_make_validator(kind, ge, gt, le, lt, choices, optional),
        metadata={"help": help, "kind": kind, "constraint": constraint, "optional": optional,
                  "choices": choices},
    )


def describe_constraint(attribute: attrs.Attribute) -> str:
    return attribute.metadata.get("constraint", "")


def config_fields(cls) -> tuple[attrs.Attribute, ...]:
    """The user-settable fields of a configuration class (those declared with :func:`param`)."""
    return tuple(a for a in attrs.fields(cls) if "help" in a.metadata)
