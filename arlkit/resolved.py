"""What ran: a run's resolved configuration, and the keys that had no effect on it.

:func:`resolved_config` turns a component config tree into a plain dict of every key's value
actually used, its parts included (an ``auto`` belief resolved for the task, as the agent
resolves it when it is built): the tree unstructured by :data:`CONVERTER` (cattrs).
:func:`structure_config` reads such a dict (from JSON) back to an equal tree. :func:`run_config` adds the environment and the horizon, for
``arlkit run --json`` and the experiment runner's records. :func:`no_effect_warnings` names
the keys a spec set that the run could not use (``transition_alpha`` when the environment
reveals its transitions, ``--cost`` in regular RL).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import attrs
import cattrs
import numpy as np

from arlkit.compose import AutoPart, Parts
from arlkit.errors import ConfigError
from arlkit.params import config_fields, shown
from arlkit.spec import config_from_data

__all__ = ["resolved_config", "structure_config", "run_config", "no_effect_warnings", "CONVERTER"]


def _is_component(cls) -> bool:
    return isinstance(cls, type) and attrs.has(cls) and hasattr(cls, "component_name")


def _unstructure_component(config) -> dict[str, Any]:
    out: dict[str, Any] = {"name": type(config).component_name}
    for a in config_fields(type(config)):
        out[a.name] = CONVERTER.unstructure(getattr(config, a.name))
    if getattr(type(config), "part_slots", None):
        from arlkit.compose import resolved_parts

        out["parts"] = {key: CONVERTER.unstructure(part) for key, part in resolved_parts(config).items()}
    return out


def _unstructure_auto(part) -> dict[str, Any]:
    return {"name": "auto", **{k: CONVERTER.unstructure(v) for k, v in part.values}}


def _make_converter() -> cattrs.Converter:
    conv = cattrs.Converter()
    # JSON has lists: a tuple field (``p=0.2;0.8``) is one; a numpy scalar is the Python number it holds.
    conv.register_unstructure_hook(tuple, lambda value: [conv.unstructure(v) for v in value])
    conv.register_unstructure_hook(np.ndarray, lambda value: conv.unstructure(value.tolist()))
    conv.register_unstructure_hook(np.generic, lambda value: value.item())
    conv.register_unstructure_hook(AutoPart, _unstructure_auto)
    conv.register_unstructure_hook_func(_is_component, _unstructure_component)
    return conv


#: The converter of config trees to JSON-ready data (:func:`resolved_config`).
CONVERTER = _make_converter()


def structure_config(data: Mapping[str, Any], kind: str, registry=None):
    """The config tree that ``data`` (:func:`resolved_config`'s output, read back from JSON)
    describes: the ``kind`` component it names, with its fields (typed, checked by their
    ``param()`` validators) and, for a composite config, each part structured the same way
    (``{"name": "auto", ...}`` as an unresolved slot). ``structure_config(resolved_config(c),
    kind) == c`` for a config ``c`` whose parts are all given (a parsed spec's are)."""
    if registry is None:
        from arlkit.registry import get_registry

        registry = get_registry()
    if not isinstance(data, Mapping) or not isinstance(data.get("name"), str):
        raise ConfigError(f"a {kind} config is a table with its component's name, got {shown(data)}")
    values = {k: v for k, v in data.items() if k not in ("name", "parts")}
    cls = registry.get(kind, data["name"]).config
    slots = {slot.key: slot for slot in getattr(cls, "part_slots", ())}
    if "parts" in data and not slots:
        raise ConfigError(f"{kind} {data['name']!r} has no parts, and its config gives some")
    config = config_from_data(cls, values, owner=data["name"], what="key")
    if not slots:
        return config
    parts = {}
    for key, part in dict(data.get("parts") or {}).items():
        if key not in slots:
            raise ConfigError(f"{kind} {data['name']!r} has no part {key!r}; its parts: {', '.join(slots)}")
        if isinstance(part, Mapping) and part.get("name") == "auto":
            parts[key] = AutoPart(slots[key].kind, tuple(sorted((k, _typed(v)) for k, v in part.items()
                                                                if k != "name")))
        else:
            parts[key] = structure_config(part, slots[key].kind, registry)
    return attrs.evolve(config, parts=Parts.of(parts, cls.part_slots))


def _typed(value):
    """A JSON value as a config holds it (lists as tuples)."""
    return tuple(_typed(v) for v in value) if isinstance(value, list) else value


def resolved_config(config, task=None, registry=None) -> dict[str, Any]:
    """``{"name": ..., key: value, ..., "parts": {slot: {"name": ..., key: value}}}`` for an
    attrs component config: the config tree unstructured (cattrs, :data:`CONVERTER`), every
    field's value (defaults included) and, for a composite config (``part_slots``), each
    part with its own fields. ``task`` resolves ``auto`` beliefs (a config the caller has
    already resolved, :func:`arlkit.agents.base.resolve_for_task`, is unstructured as it is)."""
    if task is not None:
        from arlkit.agents.base import resolve_for_task

        config = resolve_for_task(config, task, registry)
    if _is_component(type(config)):
        return CONVERTER.unstructure(config)
    out: dict[str, Any] = {"name": getattr(type(config), "component_name", type(config).__name__)}
    for a in config_fields(type(config)):
        out[a.name] = CONVERTER.unstructure(getattr(config, a.name))
    return out


def run_config(env_config, agent_config, problem, registry=None, task=None) -> dict[str, Any]:
    """The configuration a run used: ``env`` (the environment's keys as parsed), ``agent``
    (:func:`resolved_config` for the problem's task, which ``task`` passes when the caller
    holds it) and ``horizon`` (the steps, episodes, query cost and discount actually used:
    ``--episodes``/``--steps``/``--cost`` override the environment's own keys, so ``horizon``
    is the authority)."""
    task = problem.task() if task is None else task
    return {
        "env": resolved_config(env_config) if env_config is not None else {"name": problem.name},
        "agent": resolved_config(agent_config, task, registry),
        "horizon": {"steps": int(problem.horizon), "episodes": int(task.num_episodes),
                    "episode_length": None if task.episode_length is None else int(task.episode_length),
                    "query_cost": 0.0 if problem.regular_rl else float(problem.query_cost),
                    "regular_rl": bool(problem.regular_rl), "discount": float(task.discount)},
    }


def no_effect_warnings(agent_config, problem, *, cost_given: bool = False, task=None) -> list[str]:
    """One line per key the spec set that has no effect on this problem (``agent_config`` as
    parsed, before its ``auto`` parts are resolved for ``task``)."""
    from arlkit.agents.base import belief_part_names
    from arlkit.compose import resolved_parts
    from arlkit.spec import value_text

    lines = []
    if cost_given and problem.regular_rl:
        lines.append(f"--cost has no effect: {problem.name} is regular RL (every reward is observed, nothing "
                     "is queried)")
    parts = resolved_parts(agent_config) if getattr(type(agent_config), "part_slots", None) else {}
    auto = {key: part for key, part in parts.items() if isinstance(part, AutoPart) and part.values}
    if not auto:
        return lines
    from arlkit.registry import get_registry

    registry = get_registry()
    names = belief_part_names(agent_config, problem.task() if task is None else task)
    for key, part in auto.items():
        accepted = {a.name for a in config_fields(registry.get(part.kind, names[key]).config)}
        for k, v in part.values:
            if k not in accepted:
                why = {"known-transitions": "the environment reveals its transitions",
                       "known-rewards": "the environment reveals its reward means"}.get(names[key], "")
                lines.append(f"{k}={value_text(v, short=True)} has no effect: {key}=auto chose {names[key]} for {problem.name}"
                             + (f" ({why})" if why else f", which takes no {k}"))
    return lines
