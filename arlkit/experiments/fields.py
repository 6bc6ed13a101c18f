"""Field kinds for the tables and lists of experiment, report and tuned files, beyond
:func:`arlkit.params.param`'s scalars: :func:`table_field` (an attrs field with ``param()``'s
metadata and message) and the checks it takes (:func:`is_name`, :func:`table_of`,
:func:`or_none`, ...)."""

from __future__ import annotations

import math
import re
from typing import Any, Callable

import attrs

from arlkit.errors import ConfigError

__all__ = ["MAX_INT", "PLACEHOLDER", "NAME_TEXT", "table_field", "short_repr", "is_name", "is_scalar",
           "is_var_value", "is_grid_value", "table_of", "int_or_template", "or_none", "as_tuple", "choices_tuple",
           "bad_choice", "names_tuple", "name_field"]

#: Input numbers are 64-bit: larger integers are refused before any field sees them.
MAX_INT = 2 ** 63 - 1

#: A ``{variable}`` in an experiment file's string (the plan substitutes it).
PLACEHOLDER = re.compile(r"\{([A-Za-z0-9_.+\-]+)\}")
_NAME_BAD = re.compile(r"[|/\\\n\r\t\x00]")


def short_repr(value: Any) -> str:
    """``repr(value)``, cut to 80 characters (for an error message)."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def table_field(default: Any, help: str, check: Callable[[Any], bool], constraint: str, *,
                converter: Callable | None = None, explain: Callable[[Any], str | None] | None = None):
    """An attrs field for a table or list (``param()`` covers scalars), with the same
    metadata (``help``, ``constraint``) and the same error message; ``explain(value)`` may
    name the offending entry instead (``report 'pie' is not one of ...``)."""
    def validator(instance, attribute, value):
        if not check(value):
            owner = getattr(type(instance), "component_name", type(instance).__name__)
            detail = explain(value) if explain is not None else None
            if detail:
                raise ConfigError(f"{owner}: {attribute.name} {detail}")
            raise ConfigError(f"{owner}: {attribute.name} must be {constraint}, got {short_repr(value)}")

    kwargs = {"factory": default} if callable(default) else {"default": default}
    return attrs.field(**kwargs, validator=validator, converter=converter,
                       metadata={"help": help, "constraint": constraint})


def is_name(v) -> bool:
    """A label used in run keys and file names: a non-empty string without ``| / \\`` or
    control characters, at most 200 characters."""
    return isinstance(v, str) and bool(v.strip()) and len(v) <= 200 and not _NAME_BAD.search(v)


def is_scalar(v) -> bool:
    """A string, a boolean, an integer within int64 or a finite float."""
    if isinstance(v, bool) or isinstance(v, str):
        return True
    if isinstance(v, int):
        return abs(v) <= MAX_INT
    return isinstance(v, float) and math.isfinite(v)


def is_var_value(v) -> bool:
    """A variable's value: a scalar (string, boolean, number) or a list of scalars."""
    return is_scalar(v) or (isinstance(v, list) and all(is_scalar(x) for x in v))


def is_grid_value(v) -> bool:
    """A grid's values: a scalar or a non-empty list of scalars."""
    return is_scalar(v) or (isinstance(v, list) and bool(v) and all(is_scalar(x) for x in v))


def table_of(check_value) -> Callable[[Any], bool]:
    """A check: a table whose keys are non-empty strings and whose values each pass ``check_value``."""
    return lambda t: isinstance(t, dict) and all(isinstance(k, str) and k and check_value(v) for k, v in t.items())


def int_or_template(minimum: int) -> Callable[[Any], bool]:
    """A check: an integer >= ``minimum`` (within int64), or a string with a ``{variable}``."""
    def check(v):
        if isinstance(v, str):
            return bool(PLACEHOLDER.search(v))
        return not isinstance(v, bool) and isinstance(v, int) and minimum <= v <= MAX_INT
    return check


def or_none(check) -> Callable[[Any], bool]:
    """A check: ``None`` or a value that passes ``check``."""
    return lambda v: v is None or check(v)


def as_tuple(v):
    """A converter: a string as a one-element tuple, a list as a tuple."""
    if isinstance(v, str):
        return (v,)
    return tuple(v) if isinstance(v, list) else v


def choices_tuple(choices) -> Callable[[Any], bool]:
    """A check: a tuple of strings, each one of ``choices``."""
    return lambda v: isinstance(v, tuple) and all(isinstance(x, str) and x in choices for x in v)


def bad_choice(choices) -> Callable[[Any], str | None]:
    """An ``explain`` for :func:`table_field`: names the first entry not in ``choices``."""
    def explain(v):
        if isinstance(v, tuple):
            for x in v:
                if not (isinstance(x, str) and x in choices):
                    return f"{short_repr(x)} is not one of {', '.join(choices)}"
        return None
    return explain


def names_tuple(v) -> bool:
    """A tuple of :func:`is_name` labels."""
    return isinstance(v, tuple) and all(is_name(x) for x in v)


#: What :func:`is_name` accepts, as an error message says it.
NAME_TEXT = "a non-empty string without '|', '/', '\\' or control characters"


def name_field(help: str):
    """A required label field (:func:`is_name`)."""
    return table_field(None, help, is_name, NAME_TEXT)
