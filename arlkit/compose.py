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
"""

from __future__ import annotations

from typing import Mapping

import attrs

from arlkit.errors import SpecError
from arlkit.params import config_fields
from arlkit.spec import accepted_keys_text, config_from_values

__all__ = ["PartSlot", "PartChoice", "parse_with_parts", "resolved_parts"]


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
class PartChoice:
    """A part chosen in a spec: its name (or ``auto``) and the raw values routed to it."""

    name: str
    values: tuple[tuple[str, str], ...] = ()

    def config(self, registry, resolved_name: str | None = None):
        name = resolved_name or self.name
        comp = registry.get(self._kind, name)
        accepted = {a.name for a in config_fields(comp.config)}
        vals = {k: v for k, v in self.values if k in accepted}
        return config_from_values(comp.config, vals, owner=name)

    _kind: str = ""
    #: The keys the spec gave qualified (``SLOT.KEY``), which a canonical spec writes so again.
    qualified: frozenset = attrs.field(default=frozenset(), eq=False)  # spelling, not meaning


def _auto_candidates(slot: PartSlot, comps) -> list:
    """The components an ``auto`` slot may resolve to: those whose ``target`` (if they declare
    one, as beliefs do) is the slot's key, so that a reward-belief key is not taken by the
    transitions slot and then silently dropped."""
    return [c for c in comps if getattr(c.config, "target", slot.key) == slot.key]


def _other_part_hint(cls, choices, key: str, registry, owner: str) -> str:
    """Where ``key`` belongs when it is a key of a part that is not the chosen one (``u`` is
    UCB's, and the planner's selection is ``minmax``): say so, and how to choose that part."""
    for slot in cls.part_slots:
        chosen = choices[slot.key].name
        for comp in _auto_candidates(slot, registry.components(slot.kind).values()):
            if comp.name != chosen and key in {a.name for a in config_fields(comp.config)}:
                return (f" (it is a key of {slot.key}={comp.name}, and {owner}'s {slot.key} is {chosen}: "
                        f"add {slot.key}={comp.name})")
    return ""


def _slot_candidates(slot: PartSlot, name: str, registry) -> list:
    return _auto_candidates(slot, registry.components(slot.kind).values()) if name == "auto" else [
        registry.get(slot.kind, name)]


def parse_with_parts(cls, values: Mapping[str, str], registry, *, owner: str):
    """Build ``cls`` from spec values, routing part keys (qualified or flat); returns the config."""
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
    choices: dict[str, PartChoice] = {}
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
        choices[key] = PartChoice(name, tuple(sorted(mine.items())), slot.kind, qualified=frozenset(qualified[key]))
    rest = {k: v for k, v in values.items() if k not in routed}
    unknown = [k for k in rest if k not in main_keys]
    if unknown:
        accepted = [t for t in [accepted_keys_text(cls)] if t != "(none)"]
        for key in slots:
            accepted.append(f"{key}={choices[key].name}")
            for comp in candidates[key]:
                t = accepted_keys_text(comp.config)
                if t != "(none)":
                    accepted.append(t)
        hint = _other_part_hint(cls, choices, unknown[0], registry, owner)
        raise SpecError(f"{owner}: unknown key {unknown[0]!r}{hint}; accepted keys: {', '.join(accepted)}")
    config = config_from_values(cls, rest, owner=owner)
    return attrs.evolve(config, parts=choices)


def resolved_parts(config) -> dict[str, PartChoice]:
    """The config's part choices, with slot defaults for any not given (programmatic use)."""
    given = dict(getattr(config, "parts", None) or {})
    for slot in type(config).part_slots:
        if slot.key not in given:
            given[slot.key] = PartChoice(slot.default, tuple(sorted(slot.preset_values(slot.default).items())),
                                         slot.kind)
    return given
