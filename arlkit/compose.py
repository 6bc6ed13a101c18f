"""Composite component specs: a main config plus named parts, with flat keys.

A config class may declare ``part_slots = (PartSlot("rollout", "rollout", "q-learner"), ...)``.
Its spec then names each part by its slot key (``rollout=episodic``) and sets the parts'
parameters either qualified, ``SLOT.KEY`` (``rollout.temperature=0.5``), or flat
(``temperature=0.5``), which is routed to the one chosen part (or the config itself) that
declares the key; a flat key that two of them declare is refused, naming every owner and
the qualified forms. A slot whose default is ``auto`` is resolved when the agent is built (beliefs depend
on what the environment reveals); its keys are checked against every candidate. A slot may
also carry ``values``, the preset's own defaults for keys of its default part
(``PartSlot("rollout", "rollout", "episodic", values=(("learn_from", "estimates"),))``): they
apply while that part is the one used and the spec does not set the key, so two presets can
share a part and differ in its defaults.

The parsed config is a typed tree: its ``parts`` field is a :class:`Parts`, each slot holding
its part's own config object (``Parts(expansion=DelayedExpansion(k=10), ...)``), or, for a slot
left to ``auto``, an :class:`AutoPart` with the typed keys the spec gave it, which
:func:`arlkit.agents.base.resolve_for_task` replaces once, for the task, by the chosen part.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import attrs

from arlkit.errors import SpecError
from arlkit.params import config_fields
from arlkit.spec import accepted_keys_text, config_from_data, config_from_values, field_default, value_text

__all__ = ["PartSlot", "Parts", "AutoPart", "parse_with_parts", "resolved_parts", "with_parts", "part_name",
           "part_values", "default_part", "part_spec_pairs", "parts_field"]


@attrs.frozen
class PartSlot:
    key: str
    kind: str
    default: str  # a component name, or "auto"
    help: str = ""
    #: ``((key, raw value), ...)``: this preset's defaults for keys of the default part
    values: tuple[tuple[str, str], ...] = ()

    def preset_values(self, name: str) -> dict[str, str]:
        """This preset's defaults for the keys of part ``name``: ``values`` if it is the slot's
        default part, else none (another part keeps its own defaults)."""
        return dict(self.values) if name == self.default else {}

    def default_text(self) -> str:
        """``episodic`` or ``episodic (learn_from=estimates)``: the default as listings show it."""
        extra = ",".join(f"{k}={v}" for k, v in self.values)
        return f"{self.default} ({extra})" if extra else self.default


@attrs.frozen
class AutoPart:
    """A part slot left to ``auto``: resolved when the agent is built for a task
    (:func:`arlkit.agents.base.resolve_for_task`), since it depends on what the task reveals.
    ``values`` are the typed keys the spec set for it, each already checked against every
    candidate that declares it; the chosen candidate takes those it declares."""

    kind: str
    values: tuple[tuple[str, Any], ...] = ()

    name = "auto"

    def choose(self, registry, name: str):
        """The config of candidate ``name`` with the keys it declares."""
        comp = registry.get(self.kind, name)
        accepted = {a.name for a in config_fields(comp.config)}
        return config_from_data(comp.config, {k: v for k, v in self.values if k in accepted}, owner=name,
                                what="key")


@attrs.frozen(eq=True)
class Parts(Mapping):
    """A composite config's parts, slot key to part config (an attrs component config, or an
    :class:`AutoPart`), in the order of the config's ``part_slots``: an immutable mapping."""

    items_: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def of(cls, parts: Mapping[str, Any], slots=None) -> "Parts":
        order = [s.key for s in slots] if slots is not None else list(parts)
        keys = order + [k for k in parts if k not in order]
        return cls(tuple((k, parts[k]) for k in keys if k in parts))

    def __getitem__(self, key):
        for k, v in self.items_:
            if k == key:
                return v
        raise KeyError(key)

    def __iter__(self):
        return (k for k, _ in self.items_)

    def __len__(self):
        return len(self.items_)

    def __repr__(self):
        return "Parts(" + ", ".join(f"{k}={v!r}" for k, v in self.items_) + ")"

    def replace(self, **parts) -> "Parts":
        return Parts(tuple((k, parts.get(k, v)) for k, v in self.items_)
                     + tuple((k, v) for k, v in parts.items() if k not in self))


def parts_field():
    """The ``parts`` field of a composite config: its :class:`Parts`, compared and shown with it
    (empty when built in Python: :func:`resolved_parts` fills each slot's default)."""
    return attrs.field(factory=Parts, converter=_as_parts)


def _as_parts(value):
    return value if isinstance(value, Parts) else Parts.of(dict(value or {}))


def part_name(part) -> str:
    """The registered name of a part config (``auto`` for an unresolved slot)."""
    return part.name if isinstance(part, AutoPart) else getattr(type(part), "component_name", type(part).__name__)


def part_values(part) -> dict[str, Any]:
    """The keys of a part config with their typed values (an ``auto`` slot: the keys given)."""
    if isinstance(part, AutoPart):
        return dict(part.values)
    return {a.name: getattr(part, a.name) for a in config_fields(type(part))}


def default_part(slot: PartSlot, registry):
    """The part a slot holds when the spec names none: its default, with the preset's values."""
    if slot.default == "auto":
        return AutoPart(slot.kind)
    comp = registry.get(slot.kind, slot.default)
    return config_from_values(comp.config, slot.preset_values(slot.default), owner=slot.default)


def _auto_candidates(slot: PartSlot, comps) -> list:
    """The components an ``auto`` slot may resolve to: those whose ``target`` (if they declare
    one, as beliefs do) is the slot's key, so that a reward-belief key is not taken by the
    transitions slot and then silently dropped."""
    return [c for c in comps if getattr(c.config, "target", slot.key) == slot.key]


def _other_part_hint(cls, choices, key: str, registry, owner: str) -> str:
    """Where ``key`` belongs when it is a key of a part that is not the chosen one (``u`` is
    UCB's, and the planner's selection is ``minmax``): say so, and how to choose that part."""
    for slot in cls.part_slots:
        chosen = part_name(choices[slot.key])
        for comp in _auto_candidates(slot, registry.components(slot.kind).values()):
            if comp.name != chosen and key in {a.name for a in config_fields(comp.config)}:
                return (f" (it is a key of {slot.key}={comp.name}, and {owner}'s {slot.key} is {chosen}: "
                        f"add {slot.key}={comp.name})")
    return ""


def _slot_candidates(slot: PartSlot, name: str, registry) -> list:
    return _auto_candidates(slot, registry.components(slot.kind).values()) if name == "auto" else [
        registry.get(slot.kind, name)]


def parse_with_parts(cls, values: Mapping[str, str], registry, *, owner: str):
    """Build ``cls`` from spec values, routing part keys (qualified or flat); returns the config
    with its :class:`Parts` (every slot filled: a part config, or an :class:`AutoPart`)."""
    values = dict(values)
    main_keys = {a.name for a in config_fields(cls)}
    slots = {slot.key: slot for slot in cls.part_slots}
    names = {key: values.pop(key, slot.default) for key, slot in slots.items()}
    candidates = {key: _slot_candidates(slot, names[key], registry) for key, slot in slots.items()}
    cand_keys: dict[str, dict[str, list]] = {}
    for key, comps in candidates.items():
        cand_keys[key] = {}
        for comp in comps:
            for a in config_fields(comp.config):
                cand_keys[key].setdefault(a.name, []).append(comp)
    qualified: dict[str, dict[str, str]] = {key: {} for key in slots}
    for key in [k for k in values if "." in k]:
        prefix, _, sub = key.partition(".")
        raw = values.pop(key)
        if prefix not in slots:
            raise SpecError(f"{owner}: unknown key {key!r}: a qualified key is PART.KEY with PART one of "
                            f"{', '.join(slots)}")
        if sub not in cand_keys[prefix]:
            keys = ", ".join(sorted(cand_keys[prefix])) or "(none)"
            raise SpecError(f"{owner}: unknown key {key!r}: {prefix}={names[prefix]} has no key {sub!r}; its keys: "
                            f"{keys}")
        if sub in values:
            raise SpecError(f"{owner}: key {sub!r} given twice, as {sub} and as {key}")
        qualified[prefix][sub] = raw
    for key in values:
        owning = [slot for slot in slots if key in cand_keys[slot]]
        owners = [f"{slot}={names[slot]}" for slot in owning]
        # One component offered to two auto slots (a belief that names no target) is one owner.
        distinct = {frozenset((c.kind, c.name) for c in cand_keys[slot][key]) for slot in owning}
        if len(distinct) + (key in main_keys) > 1:
            forms = [f"{slot}.{key}" for slot in slots if key in cand_keys[slot]]
            mine = f"{owner}'s own key and " if key in main_keys else ""
            raise SpecError(f"{owner}: key {key!r} is {mine}a key of {' and of '.join(owners)}; write "
                            f"{' or '.join(forms)}" + (f" to set the part's ({owner}'s own {key} cannot be told "
                                                       "apart from it)" if key in main_keys else ""))
    choices: dict[str, Any] = {}
    routed: set[str] = set()
    for key, slot in slots.items():
        name = names[key]
        mine = {k: v for k, v in values.items() if k in cand_keys[key] and k not in main_keys}
        mine.update(qualified[key])
        for k, raw in slot.preset_values(name).items():
            if k not in cand_keys[key]:  # a preset's own mistake, found at its first use
                raise SpecError(f"{owner}: its default {k}={raw} is not a key of {key}={name}")
            mine.setdefault(k, raw)
        for k, raw in mine.items():  # check each value now, not later when the run starts
            for comp in cand_keys[key][k]:
                config_from_values(comp.config, {k: raw}, owner=comp.name)
        routed |= set(mine) & set(values)
        if name == "auto":  # typed now (checked above against every candidate), chosen per task later
            typed = {k: config_from_values(cand_keys[key][k][0].config, {k: raw}, owner=cand_keys[key][k][0].name)
                     for k, raw in mine.items()}
            choices[key] = AutoPart(slot.kind, tuple(sorted((k, getattr(c, k)) for k, c in typed.items())))
        else:
            choices[key] = config_from_values(candidates[key][0].config, mine, owner=name)
    rest = {k: v for k, v in values.items() if k not in routed}
    unknown = [k for k in rest if k not in main_keys]
    if unknown:
        accepted = [t for t in [accepted_keys_text(cls)] if t != "(none)"]
        for key in slots:
            accepted.append(f"{key}={part_name(choices[key])}")
            for comp in candidates[key]:
                t = accepted_keys_text(comp.config)
                if t != "(none)":
                    accepted.append(t)
        hint = _other_part_hint(cls, choices, unknown[0], registry, owner)
        raise SpecError(f"{owner}: unknown key {unknown[0]!r}{hint}; accepted keys: {', '.join(accepted)}")
    config = config_from_values(cls, rest, owner=owner)
    return attrs.evolve(config, parts=Parts.of(choices, cls.part_slots))


def resolved_parts(config, registry=None) -> Parts:
    """The config's parts, with each slot's default part for any not given (a config built in
    Python, ``BAMCPConfig(sims=100)``, names none)."""
    given = dict(getattr(config, "parts", None) or {})
    missing = [slot for slot in type(config).part_slots if slot.key not in given]
    if not missing and isinstance(getattr(config, "parts", None), Parts):
        return config.parts
    if missing:
        if registry is None:
            from arlkit.registry import get_registry

            registry = get_registry()
        for slot in missing:
            given[slot.key] = default_part(slot, registry)
    return Parts.of(given, type(config).part_slots)


def with_parts(config, registry=None):
    """``config`` with every part slot filled (:func:`resolved_parts`)."""
    parts = resolved_parts(config, registry)
    return config if parts is getattr(config, "parts", None) else attrs.evolve(config, parts=parts)


def _slot_keys(slot: PartSlot, part, registry) -> set[str]:
    """The keys a flat spec key could reach in this slot: its part's, or every candidate's."""
    if isinstance(part, AutoPart):
        return {a.name for c in _slot_candidates(slot, "auto", registry) for a in config_fields(c.config)}
    return {a.name for a in config_fields(type(part))}


def part_spec_pairs(config, registry=None) -> list[str]:
    """The ``key=value`` pairs a spec needs to choose ``config``'s parts: a slot's part where it
    is not the slot's default, and each part key that differs from its default (the preset's,
    for a preset's default part), qualified ``SLOT.KEY`` where a flat key would be ambiguous."""
    if registry is None:
        from arlkit.registry import get_registry

        registry = get_registry()
    slots = {slot.key: slot for slot in type(config).part_slots}
    parts = resolved_parts(config, registry)
    main_keys = {a.name for a in config_fields(type(config))}
    reach = {key: _slot_keys(slots[key], part, registry) for key, part in parts.items() if key in slots}
    out = []
    for key, part in parts.items():
        slot = slots.get(key)
        name = part_name(part)
        if slot is None or name != slot.default:
            out.append(f"{key}={name}")
        if isinstance(part, AutoPart):
            baseline: dict[str, Any] = {}
        else:
            baseline = {a.name: field_default(a) for a in config_fields(type(part))}
            if slot is not None and name == slot.default and slot.values:
                baseline.update(part_values(config_from_values(type(part), slot.preset_values(name), owner=name)))
        for k, v in part_values(part).items():
            if k in baseline and baseline[k] == v:
                continue
            shared = k in main_keys or any(k in keys for other, keys in reach.items() if other != key)
            out.append(f"{key + '.' if shared else ''}{k}={value_text(v, short=True)}")
    return out
