"""Composite component specs: a main config plus named parts, with flat keys.

A config class may declare ``part_slots = (PartSlot("rollout", "rollout", "q-learner"), ...)``.
Its spec then names each part by its slot key (``rollout=episodic``) and sets the parts'
parameters with flat keys (``temperature=0.5``), which are routed to the part that declares
them. A slot whose default is ``auto`` is resolved when the agent is built (beliefs depend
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


def parse_with_parts(cls, values: Mapping[str, str], registry, *, owner: str):
    """Build ``cls`` from flat spec values, routing part keys; returns the config."""
    values = dict(values)
    main_keys = {a.name for a in config_fields(cls)}
    choices: dict[str, PartChoice] = {}
    routed: set[str] = set()
    for slot in cls.part_slots:
        name = values.pop(slot.key, slot.default)
        table = registry.components(slot.kind)
        if name == "auto":
            candidates = _auto_candidates(slot, table.values())
        else:
            candidates = [registry.get(slot.kind, name)]
        cand_keys = {}
        for comp in candidates:
            for a in config_fields(comp.config):
                cand_keys.setdefault(a.name, []).append(comp)
        mine = {k: v for k, v in values.items() if k in cand_keys and k not in main_keys}
        for key, raw in slot.preset_values(name).items():
            if key not in cand_keys:  # a preset's own mistake, found at its first use
                raise SpecError(f"{owner}: its default {key}={raw} is not a key of {slot.key}={name}")
            mine.setdefault(key, raw)
        for key, raw in mine.items():  # check each value now, not later when the run starts
            for comp in cand_keys[key]:
                config_from_values(comp.config, {key: raw}, owner=comp.name)
        routed |= set(mine) & set(values)
        choices[slot.key] = PartChoice(name, tuple(sorted(mine.items())), slot.kind)
    rest = {k: v for k, v in values.items() if k not in routed}
    unknown = [k for k in rest if k not in main_keys]
    if unknown:
        accepted = [t for t in [accepted_keys_text(cls)] if t != "(none)"]
        for slot in cls.part_slots:
            accepted.append(f"{slot.key}={choices[slot.key].name}")
            ch = choices[slot.key]
            comps = _auto_candidates(slot, registry.components(slot.kind).values()) if ch.name == "auto" else [
                registry.get(slot.kind, ch.name)]
            for comp in comps:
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
