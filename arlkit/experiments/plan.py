"""Expanding an experiment, for one budget, into runs (:class:`Cell` objects).

:func:`plan` fills the ``{name}`` placeholders (from the run's grid point, the tuned
values, then ``[vars]`` with the budget's and ``--set`` overrides), expands every grid, and
gives each run a stable key and seed. Before it expands anything it counts the runs the
plan will have and refuses a plan larger than :data:`MAX_PLAN_RUNS` with one line naming
the count, so a grid of ``range(1000000000)`` or ``--set runs=1000000000`` costs nothing.
Every distinct environment and agent spec is checked before any run starts.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
from typing import Any, Mapping

import attrs

from arlkit.errors import ArlkitError, ConfigError
from arlkit.experiments.files import key_text
from arlkit.experiments.fields import PLACEHOLDER
from arlkit.experiments.spec import Experiment, build
from arlkit.experiments.tuned import TunedFile, tuned_from_dict
from arlkit.params import param

__all__ = ["Cell", "plan", "plan_size", "run_seed", "run_key", "substitute", "check_agent_spec",
           "MAX_PLAN_RUNS", "MAX_TEXT", "MAX_VALUE_SIZE"]

#: The most runs one plan may have. A run's plan entry costs about 2 KB, so this bounds the
#: plan at a few hundred MB; the largest shipped plan (tune at the paper budget) has about
#: 3,000 runs.
MAX_PLAN_RUNS = 100_000
#: The longest string a placeholder substitution may produce.
MAX_TEXT = 10_000
#: The largest value (list entries plus characters) a substitution may produce: ten times
#: the plan's run bound, far beyond any grid (the shipped files' largest list has 13 entries).
MAX_VALUE_SIZE = 1_000_000


@attrs.frozen
class Cell:
    """One run: everything a worker needs, as plain data (it crosses process boundaries)."""

    key: str
    experiment: str
    group: str
    agent: str
    point: dict
    group_point: dict
    rep: int
    seed: int
    env_spec: str
    agent_spec: str
    episodes: int | None
    steps: int | None
    cost: float | None
    mode: str
    record: tuple
    chunk_sims: int
    weight: float = 1.0

    def to_dict(self) -> dict:
        d = attrs.asdict(self)
        d["record"] = list(self.record)
        return d

    def fingerprint(self) -> dict:
        """What a finished record must match for its run to count as done."""
        return {"env_spec": self.env_spec, "agent_spec": self.agent_spec, "episodes": self.episodes,
                "steps": self.steps, "cost": self.cost, "seed": self.seed, "mode": self.mode}


@attrs.frozen
class _GroupValues:
    """A group's run count, horizon and cost after substitution (validated by ``param()``)."""

    component_name = "group"
    runs: int = param(1, "repeats per grid point", kind=int, ge=1)
    episodes: int | None = param(None, "episodes", kind=int, ge=1, optional=True)
    steps: int | None = param(None, "steps", kind=int, ge=1, optional=True)
    cost: float | None = param(None, "query cost", kind=float, ge=0, optional=True)


@attrs.frozen
class _ExperimentValues:
    component_name = "experiment"
    chunk_sims: int = param(0, "simulations between root snapshots", kind=int, ge=0)


# --- substitution ---------------------------------------------------------------------------
def substitute(value: Any, scopes: list[Mapping], where: str) -> Any:
    """Fill ``{name}`` placeholders; ``"{name}"`` alone keeps the variable's type.

    A variable's value is itself substituted (with the same scopes); a variable that refers
    back to itself is an error naming the cycle, no string may exceed ``MAX_TEXT``
    characters (so ``a = "{b}{b}"``, ``b = "{c}{c}"``, ... cannot blow up), and no value may
    exceed ``MAX_VALUE_SIZE`` (list entries plus characters, a shared sub-list counted each
    time it appears), checked as each list is built, before anything larger exists: lists
    that refer to each other (``a1 = ["{a0}", "{a0}", ...]``, ``a2 = ["{a1}", ...]``, ...)
    grow tenfold a level and would otherwise need gigabytes once written out.
    """
    return _subst(value, scopes, where, (), {})[0]


def _subst(value, scopes, where, chain, memo) -> tuple[Any, int]:
    """``(value substituted, its size)``: see :func:`substitute`."""
    if isinstance(value, list):
        items = [_subst(v, scopes, where, chain, memo) for v in value]
        size = 1 + sum(n for _, n in items)
        if size > MAX_VALUE_SIZE:
            raise ConfigError(f"{where}: substituting the variables gives a list of more than {MAX_VALUE_SIZE:,} "
                              f"entries and characters (lists that refer to each other multiply)")
        return [v for v, _ in items], size
    if not isinstance(value, str):
        return value, 1
    whole = PLACEHOLDER.fullmatch(value.strip())
    if whole:
        return _resolve(whole.group(1), scopes, where, chain, memo)

    def repl(m):
        v, _ = _resolve(m.group(1), scopes, where, chain, memo)
        if isinstance(v, (list, dict)):
            raise ConfigError(f"{where}: {{{m.group(1)}}} is a list and cannot be part of a string")
        return _fmt(v)

    out = PLACEHOLDER.sub(repl, value)
    if len(out) > MAX_TEXT:
        raise ConfigError(f"{where}: substituting the variables gives a string longer than {MAX_TEXT} characters")
    return out, max(len(out), 1)


def _resolve(name, scopes, where, chain, memo) -> tuple[Any, int]:
    if name in chain:
        raise ConfigError(f"{where}: variable {{{name}}} refers to itself ({' -> '.join(chain + (name,))})")
    if name in memo:
        return memo[name]
    for scope in scopes:
        if name in scope:
            memo[name] = _subst(scope[name], scopes, where, chain + (name,), memo)
            return memo[name]
    known = sorted(key_text(k) for k in {k for s in scopes for k in s})
    shown = ", ".join(known[:40]) + (", ..." if len(known) > 40 else "")
    raise ConfigError(f"{where}: unknown variable {{{name}}}; defined: {shown or '(none)'}")


def _fmt(v: Any) -> str:
    """How a value appears in a spec string or a run key: ``3``, ``0.5``, ``true``, ``word``."""
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    return json.dumps(v)


_RANGE = re.compile(r"^range\(\s*(-?\d{1,18})\s*(?:,\s*(-?\d{1,18})\s*)?\)$")


def _grid_values(raw: Any, scopes, where) -> list | range:
    """A grid entry's values: a list, or a ``range`` (never expanded here: it may be huge)."""
    v = substitute(raw, scopes, where)
    if isinstance(v, str):
        m = _RANGE.match(v.strip())
        if m:
            a, b = (int(m.group(1)), int(m.group(2))) if m.group(2) is not None else (0, int(m.group(1)))
            if b <= a:
                raise ConfigError(f"{where}: {v.strip()} is empty")
            return range(a, b)
        return [v]
    if isinstance(v, list):
        if not v:
            raise ConfigError(f"{where}: a grid list must not be empty")
        for x in v:
            if isinstance(x, (list, dict)):
                raise ConfigError(f"{where}: a grid value must be a string, number or boolean, got {x!r}")
        return v
    return [v]


def run_seed(experiment: str, base_seed: int, group: str, group_point: Mapping, rep: int) -> int:
    """The seed of a run: a hash of the experiment, its base seed, the group, the group's
    grid point and the repeat index. Agents (and agent hyperparameters) are not part of
    it, so every agent meets the same random draws (common random numbers)."""
    text = f"{experiment}|{base_seed}|{group}|{_point_text(group_point)}|{rep}"
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") & (2 ** 63 - 1)


def _point_text(point: Mapping) -> str:
    return ",".join(f"{k}={_fmt(v)}" for k, v in point.items())


def run_key(group: str, agent: str, point: Mapping, rep: int) -> str:
    return f"{group}|{agent}|{_point_text(point)}|{rep}"


def _estimate_weight(agent_spec: str, horizon: int, mode: str) -> float:
    """A rough cost (for the progress bar's ETA): steps times simulations per step."""
    m = re.search(r"(?:^|[:,])sims=(\d{1,30})", agent_spec)
    sims = int(m.group(1)) if m else 0
    return (1 if mode == "first-decision" else max(horizon, 1)) * (1.0 + sims)


# --- the plan -------------------------------------------------------------------------------
@attrs.frozen
class _Setup:
    """What every group of a plan shares."""

    exp: Experiment
    vars: dict
    tuned: TunedFile
    agents: tuple
    groups: tuple

    def group_scopes(self, g, gpoint) -> list:
        return [gpoint, self.tuned.per_group.get(g.name, {}), self.tuned.params, self.vars]

    def group_agents(self, g) -> list:
        return [a for a in self.exp.agents if (g.agents is None or a.name in g.agents)
                and (not self.agents or a.name in self.agents)]

    def group_values(self, g) -> tuple[dict, int]:
        gw = f"{self.exp.source} group {g.name!r}"
        gvals = {k: _grid_values(v, [self.vars], f"{gw} grid.{key_text(k)}") for k, v in g.grid.items()}
        runs = build(_GroupValues, {"runs": substitute(g.runs, [self.vars], f"{gw} runs")}, gw).runs
        return gvals, runs


def _setup(exp, budget, overrides, tuned, agents, groups) -> _Setup:
    vars_ = exp.resolved_vars(budget, overrides)
    tuned_file = tuned if isinstance(tuned, TunedFile) else tuned_from_dict(tuned or {}, "the tuned values")
    names = [a.name for a in exp.agents]
    for sel, what, known in ((agents, "agent", names), (groups, "group", [g.name for g in exp.groups])):
        for s in sel or ():
            if s not in known:
                raise ConfigError(f"--{what}s: {exp.name} has no {what} {s!r}; {what}s: {', '.join(known)}")
    return _Setup(exp, vars_, tuned_file, tuple(agents or ()), tuple(groups or ()))


def plan_size(exp: Experiment, budget: str = "paper", *, overrides=None, tuned=None, agents=None,
              groups=None) -> int:
    """How many runs :func:`plan` would produce, computed without expanding any grid; a
    plan over :data:`MAX_PLAN_RUNS` is refused with one line naming the count. (Agent grids
    are sized at each group's first grid point.)"""
    return _size(_setup(exp, budget, overrides, tuned, agents, groups))


def _size(s: _Setup) -> int:
    total = 0
    for g in s.exp.groups:
        if s.groups and g.name not in s.groups:
            continue
        gvals, runs = s.group_values(g)
        points = math.prod(len(v) for v in gvals.values())
        first = {k: v[0] for k, v in gvals.items()}
        scopes = s.group_scopes(g, first)
        settings = sum(math.prod(len(_grid_values(v, scopes, f"{s.exp.source} agent {a.name!r} grid.{key_text(k)}"))
                                 for k, v in a.grid.items()) for a in s.group_agents(g))
        n = points * runs * settings
        total += n
        if total > MAX_PLAN_RUNS:
            raise ConfigError(f"{s.exp.name}: the plan has {total:,} runs or more (group {g.name!r} alone: "
                              f"{points:,} grid points x {runs:,} runs x {settings:,} agent settings = {n:,}), "
                              f"more than the limit of {MAX_PLAN_RUNS:,}; use a smaller grid or fewer runs")
    return total


def plan(exp: Experiment, budget: str = "paper", *, overrides: Mapping[str, Any] | None = None,
         tuned: TunedFile | Mapping | None = None, agents: list[str] | None = None,
         groups: list[str] | None = None) -> list[Cell]:
    """Expand ``exp`` for ``budget`` into one :class:`Cell` per run, in a stable order.

    ``tuned`` is a :class:`TunedFile` (or its table) consulted before ``[vars]``;
    ``agents``/``groups`` keep only those names.
    """
    s = _setup(exp, budget, overrides, tuned, agents, groups)
    _size(s)
    chunk = substitute(exp.chunk_sims, [s.vars], f"{exp.source} chunk_sims")
    chunk_sims = build(_ExperimentValues, {"chunk_sims": chunk}, exp.source).chunk_sims
    cells: list[Cell] = []
    seen: set[str] = set()
    for g in exp.groups:
        if s.groups and g.name not in s.groups:
            continue
        gw = f"{exp.source} group {g.name!r}"
        gvals, runs = s.group_values(g)
        for gpoint_vals in itertools.product(*gvals.values()):
            gpoint = dict(zip(gvals, gpoint_vals))
            gscopes = s.group_scopes(g, gpoint)
            env_spec = substitute(g.env, gscopes, f"{gw} env")
            cost = gpoint.get("cost", g.cost if g.cost is not None else exp.cost)
            values = {k: substitute(v, gscopes, f"{gw} {k}") for k, v in (
                ("episodes", gpoint.get("episodes", g.episodes)), ("steps", gpoint.get("steps", g.steps)),
                ("cost", cost)) if v is not None}
            resolved = build(_GroupValues, values, gw)
            if resolved.episodes is not None and resolved.steps is not None:
                raise ConfigError(f"{gw}: give episodes or steps, not both")
            if not isinstance(env_spec, str):
                raise ConfigError(f"{gw} env: must be a spec string, got {env_spec!r}")
            for a in s.group_agents(g):
                aw = f"{exp.source} agent {a.name!r}"
                avals = {k: _grid_values(v, gscopes, f"{aw} grid.{key_text(k)}") for k, v in a.grid.items()}
                for apoint_vals in itertools.product(*avals.values()):
                    apoint = dict(zip(avals, apoint_vals))
                    agent_spec = substitute(a.spec, [apoint] + gscopes, f"{aw} spec")
                    if not isinstance(agent_spec, str):
                        raise ConfigError(f"{aw} spec: must be a spec string, got {agent_spec!r}")
                    point = {**gpoint, **apoint}
                    for rep in range(runs):
                        key = run_key(g.name, a.name, point, rep)
                        if key in seen:
                            raise ConfigError(f"{exp.source}: two runs share the key {key!r}")
                        seen.add(key)
                        if len(cells) >= MAX_PLAN_RUNS:  # the size estimate was low (a grid that varies)
                            raise ConfigError(f"{exp.name}: the plan has more than {MAX_PLAN_RUNS:,} runs; "
                                              f"use a smaller grid or fewer runs")
                        cells.append(Cell(
                            key=key, experiment=exp.name, group=g.name, agent=a.name, point=point,
                            group_point=gpoint, rep=rep, seed=run_seed(exp.name, exp.seed, g.name, gpoint, rep),
                            env_spec=env_spec, agent_spec=agent_spec, episodes=resolved.episodes,
                            steps=resolved.steps, cost=resolved.cost, mode=exp.mode, record=exp.record,
                            chunk_sims=chunk_sims, weight=0.0))
    if not cells:
        raise ConfigError(f"{exp.name}: the selection leaves no runs")
    return _checked(exp, cells)


def _checked(exp: Experiment, cells: list[Cell]) -> list[Cell]:
    """Validate every distinct spec once, before any run starts, and weigh runs for the ETA."""
    from arlkit import make_problem
    from arlkit.registry import get_registry

    reg = get_registry()
    horizons: dict[tuple, int] = {}
    checked_agents: set[str] = set()
    out = []
    for c in cells:
        pk = (c.env_spec, c.episodes, c.steps, c.cost)
        if pk not in horizons:
            try:
                horizons[pk] = make_problem(c.env_spec, episodes=c.episodes, steps=c.steps, cost=c.cost).horizon
            except ArlkitError as err:
                raise ConfigError(f"{exp.name} group {c.group!r}: environment {c.env_spec!r}: {err}") from None
        if c.agent_spec not in checked_agents:
            check_agent_spec(reg, c.agent_spec, f"{exp.name} agent {c.agent!r}")
            checked_agents.add(c.agent_spec)
        out.append(attrs.evolve(c, weight=_estimate_weight(c.agent_spec, horizons[pk], c.mode)))
    return out


def check_agent_spec(reg, spec: str, where: str):
    """Parse an agent spec, turning 'unknown agent' into a message that says what to do."""
    from arlkit.errors import SpecError
    from arlkit.spec import parse_spec

    name, _ = parse_spec(spec, what="agent")
    if name not in reg.components("agent"):
        known = ", ".join(sorted(reg.components("agent"))) or "(none)"
        raise SpecError(f"{where}: spec {spec!r} names agent {name!r}, which is not registered "
                        f"(registered agents: {known}); install the plugin that provides it "
                        f"(see 'arlkit plugins'), or leave it out with --agents")
    try:
        reg.config("agent", spec)
    except SpecError as err:
        raise SpecError(f"{where}: {err}") from None
