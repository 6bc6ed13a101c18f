"""The component-spec grammar used everywhere a component is named.

    SPEC  := NAME [ ":" PAIR { "," PAIR } ]
    PAIR  := KEY "=" VALUE
    VALUE := a number, true/false, a word, ``auto`` (for optional fields), or a list
             of numbers separated by ";" (``bandit:p=0.2;0.8``)

Examples: ``late-fork:n=4``, ``bandit:p=0.2;0.8``, ``bamcp++:sims=20000,k=10``.
"""

from __future__ import annotations

from typing import Any, Mapping

import attrs

from arlkit.errors import ConfigError, SpecError
from arlkit.params import REQUIRED, config_fields, shown

__all__ = ["parse_spec", "config_from_values", "config_from_data", "format_spec", "accepted_keys_text", "default_text",
           "value_text", "field_default"]


def parse_spec(text: str, *, what: str = "component") -> tuple[str, dict[str, str]]:
    """Split ``NAME:key=value,...`` into the name and a dict of raw string values."""
    if not isinstance(text, str) or not text.strip():
        raise SpecError(f"empty {what} spec; write NAME or NAME:key=value,key=value")
    name, _, rest = text.strip().partition(":")
    name = name.strip()
    if not name:
        raise SpecError(f"{what} spec {text!r} has no name before ':'")
    values: dict[str, str] = {}
    if rest.strip():
        for pair in rest.split(","):
            key, eq, value = pair.partition("=")
            key, value = key.strip(), value.strip()
            if not eq or not key or not value:
                raise SpecError(f"{what} spec {text!r}: {pair.strip()!r} is not key=value")
            if key in values:
                raise SpecError(f"{what} spec {text!r}: key {key!r} given twice")
            values[key] = value
    return name, values


def _convert(raw: str, attribute: attrs.Attribute, owner: str) -> Any:
    meta = attribute.metadata
    kind = meta["kind"]
    allowed = meta["constraint"]
    if meta.get("optional") and raw.lower() in ("auto", "none"):
        return None

    def fail():
        return SpecError(f"{owner}: {attribute.name} must be {allowed}, got {shown(raw)}")

    if kind in (int, float, "floats", "ints") and not raw.isascii():  # int() reads full-width digits: "１０"
        raise fail()
    try:
        if kind is bool:
            low = raw.lower()
            if low in ("true", "yes", "1", "on"):
                return True
            if low in ("false", "no", "0", "off"):
                return False
            raise fail()
        if kind is int:
            return int(raw)
        if kind is float:
            return float(raw)
        if kind in ("floats", "ints"):
            entries = raw.split(";")
            if len(entries) > 1 and entries[-1].strip() == "":
                entries = entries[:-1]  # a trailing ';' ends the list
            if any(not x.strip() for x in entries):  # "0.5;;0.5": an entry left out is no entry
                raise fail()
            return tuple((float if kind == "floats" else int)(x) for x in entries)
        if meta.get("choices") is not None and isinstance(meta["choices"][0], (int, float)):
            return type(meta["choices"][0])(raw)
        return raw
    except ValueError:
        raise fail() from None


def accepted_keys_text(cls) -> str:
    parts = [f"{a.name}={default_text(a)}" for a in config_fields(cls)]
    return ", ".join(parts) if parts else "(none)"


def default_text(a: attrs.Attribute) -> str:
    """A field's default as a spec writes it (``auto``, ``0.2;0.8``, ``(required)``)."""
    d = a.default
    if d is REQUIRED:
        return "(required)"
    if isinstance(d, attrs.Factory):  # type: ignore[arg-type]
        d = d.factory()
    if d is None:
        return "auto"
    if isinstance(d, tuple) and any(isinstance(x, tuple) for x in d):  # a nested list kind (files only)
        return str(_as_lists(d))
    if isinstance(d, tuple):
        return ";".join(str(x) for x in d)
    if isinstance(d, bool):
        return str(d).lower()
    return str(d)


def _as_lists(value):
    return [_as_lists(v) for v in value] if isinstance(value, tuple) else value


def config_from_values(cls, values: Mapping[str, str], *, owner: str | None = None, extra_ok=()):
    """Build an attrs config of class ``cls`` from raw string values.

    Unknown keys raise :class:`SpecError` listing the accepted keys with their defaults;
    a bad value names the key and its allowed range.
    """
    owner = owner or getattr(cls, "component_name", cls.__name__)
    fields = {a.name: a for a in config_fields(cls)}
    kwargs = {}
    for key, raw in values.items():
        if key in extra_ok:
            continue
        if key not in fields:
            raise SpecError(f"{owner}: unknown key {key!r}; accepted keys: {accepted_keys_text(cls)}")
        kwargs[key] = _convert(raw, fields[key], owner) if isinstance(raw, str) else raw
    for name, a in fields.items():
        if a.default is REQUIRED and name not in kwargs:
            raise SpecError(f"{owner}: key {name!r} is required ({a.metadata['help']}): "
                            f"write {owner}:{name}=...")
    try:
        return cls(**kwargs)
    except ConfigError as err:
        raise SpecError(str(err)) from None


def config_from_data(cls, data: Mapping[str, Any], *, owner: str, what: str = "field"):
    """Build an attrs config of class ``cls`` from typed values (a parsed TOML or JSON table):
    no text is converted, so ``"5"`` is not a number and ``true`` is not a probability.

    Unknown and missing required ``what``s raise :class:`ConfigError` naming them; a bad
    value names the field and its allowed range (the ``param()`` validators).
    """
    fields = {a.name: a for a in config_fields(cls)}
    unknown = [key for key in data if key not in fields]
    if unknown:
        raise ConfigError(f"{owner}: unknown {what} {shown(unknown[0])}; accepted {what}s: {', '.join(fields)}")
    for name, a in fields.items():
        if a.default is REQUIRED and name not in data:
            raise ConfigError(f"{owner}: missing required {what} {name!r} ({a.metadata['help']})")
    return cls(**data)


def value_text(value, *, short: bool = False) -> str:
    """A typed value as a spec writes it (``0.2;0.8``, ``true``, ``auto``); ``short`` writes a
    whole float as an integer (``u=2``, as a part's key is usually written)."""
    if short and isinstance(value, float) and value.is_integer() and abs(value) < 2**53:
        return str(int(value))
    if isinstance(value, tuple):
        return ";".join(value_text(v, short=True) if short else repr(v) if isinstance(v, float) else str(v)
                        for v in value)
    if isinstance(value, bool):
        return str(value).lower()
    if value is None:
        return "auto"
    return str(value)


def field_default(a: attrs.Attribute):
    return a.default.factory() if isinstance(a.default, attrs.Factory) else a.default  # type: ignore


def format_spec(name: str, config) -> str:
    """The canonical spec text for a config: only fields that differ from their defaults (a
    composite config's parts too: :func:`arlkit.compose.part_spec_pairs`)."""
    parts = [f"{a.name}={value_text(getattr(config, a.name))}" for a in config_fields(type(config))
             if getattr(config, a.name) != field_default(a)]
    if getattr(type(config), "part_slots", None):
        from arlkit.compose import part_spec_pairs

        parts.extend(part_spec_pairs(config))
    return name + (":" + ",".join(parts) if parts else "")
