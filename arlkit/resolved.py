"""What ran: a run's resolved configuration, and the keys that had no effect on it.

:func:`resolved_config` turns a component config into a plain dict of every key's value
actually used, its parts included (an ``auto`` belief resolved for the task, as the agent
resolves it when it is built). :func:`run_config` adds the environment and the horizon, for
``arlkit run --json`` and the experiment runner's records. :func:`no_effect_warnings` names
the keys a spec set that the run could not use (``transition_alpha`` when the environment
reveals its transitions, ``--cost`` in regular RL).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from arlkit.params import config_fields

__all__ = ["resolved_config", "run_config", "no_effect_warnings"]


def _plain(value):
    """A config value as JSON-ready data (tuples become lists, numpy scalars Python numbers)."""
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def _resolved_part_names(config, task) -> dict[str, str]:
    from arlkit.compose import resolved_parts

    names = {key: choice.name for key, choice in resolved_parts(config).items()}
    if task is not None and {"rewards", "transitions"} <= set(names):
        from arlkit.agents.base import belief_part_names

        names.update(belief_part_names(config, task))
    return names


def resolved_config(config, task=None, registry=None) -> dict[str, Any]:
    """``{"name": ..., key: value, ..., "parts": {slot: {"name": ..., key: value}}}`` for an
    attrs component config: every field's value (defaults included) and, for a composite
    config (``part_slots``), each part with its own fields. ``task`` resolves ``auto`` beliefs."""
    out: dict[str, Any] = {"name": getattr(type(config), "component_name", type(config).__name__)}
    for a in config_fields(type(config)):
        out[a.name] = _plain(getattr(config, a.name))
    if getattr(type(config), "part_slots", None):
        from arlkit.compose import resolved_parts
        from arlkit.registry import get_registry

        registry = registry or get_registry()
        names = _resolved_part_names(config, task)
        parts = {}
        for key, choice in resolved_parts(config).items():
            name = names[key]
            if name == "auto":
                parts[key] = {"name": "auto"}
                continue
            part = choice.config(registry, name)
            parts[key] = {"name": name, **{k: v for k, v in resolved_config(part).items() if k != "name"}}
        out["parts"] = parts
    return out


def run_config(env_config, agent_config, problem, registry=None) -> dict[str, Any]:
    """The configuration a run used: ``env`` (the environment's keys as parsed), ``agent``
    (:func:`resolved_config` for the problem's task) and ``horizon`` (the steps, episodes,
    query cost and discount actually used: ``--episodes``/``--steps``/``--cost`` override the
    environment's own keys, so ``horizon`` is the authority)."""
    task = problem.task()
    return {
        "env": resolved_config(env_config) if env_config is not None else {"name": problem.name},
        "agent": resolved_config(agent_config, task, registry),
        "horizon": {"steps": int(problem.horizon), "episodes": int(task.num_episodes),
                    "episode_length": None if task.episode_length is None else int(task.episode_length),
                    "query_cost": 0.0 if problem.regular_rl else float(problem.query_cost),
                    "regular_rl": bool(problem.regular_rl), "discount": float(task.discount)},
    }


def no_effect_warnings(agent_config, problem, *, cost_given: bool = False) -> list[str]:
    """One line per key the spec set that has no effect on this problem."""
    from arlkit.compose import resolved_parts

    lines = []
    if cost_given and problem.regular_rl:
        lines.append(f"--cost has no effect: {problem.name} is regular RL (every reward is observed, nothing "
                     "is queried)")
    if not getattr(type(agent_config), "part_slots", None):
        return lines
    from arlkit.registry import get_registry

    registry = get_registry()
    task = problem.task()
    names = _resolved_part_names(agent_config, task)
    for key, choice in resolved_parts(agent_config).items():
        if choice.name != "auto" or not choice.values or names[key] == "auto":
            continue
        comp = registry.get(choice._kind, names[key])
        accepted = {a.name for a in config_fields(comp.config)}
        for k, v in choice.values:
            if k not in accepted:
                why = {"known-transitions": "the environment reveals its transitions",
                       "known-rewards": "the environment reveals its reward means"}.get(names[key], "")
                lines.append(f"{k}={v} has no effect: {key}=auto chose {names[key]} for {problem.name}"
                             + (f" ({why})" if why else f", which takes no {k}"))
    return lines
