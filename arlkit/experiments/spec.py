"""Experiment files: declarative TOML descriptions of a set of runs.

An experiment file names groups (environments, each with an optional parameter grid),
agents (specs, each with an optional hyperparameter grid), the number of repeated runs,
and the report to draw. Every scalable quantity is a *variable*: ``[vars]`` holds the
paper's setting and ``[budgets.NAME]`` overrides some of them. Strings may use
``{name}`` placeholders; a value that is exactly ``"{name}"`` takes the variable's value
unchanged (a list, a number). The format is documented in ``docs/experiments.md``.

:func:`load_experiment` reads and validates a file; :func:`plan` expands it, for one
budget, into :class:`Cell` objects: one per run, each with a stable key and seed.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import attrs

from arlkit.errors import ConfigError

__all__ = ["Experiment", "Group", "AgentEntry", "Reference", "Cell", "load_experiment", "plan",
           "shipped_experiments", "experiment_path", "run_seed", "REPORT_KINDS", "MODES"]

REPORT_KINDS = ("table", "curve", "query-prob", "q-vs-sims", "scatter", "tune")
MODES = ("run", "first-decision")
RECORDABLE = ("queried", "actions", "states", "rewards")
#: Point variables that change the problem rather than a spec string.
PROBLEM_VARS = ("episodes", "steps", "cost")

_PLACEHOLDER = re.compile(r"\{([A-Za-z0-9_.+\-]+)\}")
_NAME_OK = re.compile(r"^[^|/\\\n]+$")


# --- the file model -------------------------------------------------------------------------
@attrs.frozen
class Group:
    """A row of a table or a panel of a figure: one environment spec and its grid."""

    name: str
    env: str
    grid: dict = attrs.field(factory=dict)
    runs: Any = 1
    agents: tuple | None = None
    episodes: Any = None
    steps: Any = None
    cost: Any = None
    paper: dict = attrs.field(factory=dict)


@attrs.frozen
class AgentEntry:
    """One agent: a label, a spec template and an optional hyperparameter grid."""

    name: str
    spec: str
    grid: dict = attrs.field(factory=dict)


@attrs.frozen
class Reference:
    """A straight reference line ``slope * x + intercept`` drawn on curve reports."""

    label: str
    slope: float = 0.0
    intercept: float = 0.0
    groups: tuple | None = None


@attrs.frozen
class Experiment:
    name: str
    source: str
    title: str
    paper: str
    description: str
    reports: tuple
    x: str | None
    x_label: str | None
    metric: str
    mode: str
    record: tuple
    cost: float | None
    seed: int
    tuned: str | None
    tune_global: str | None
    chunk_sims: Any
    vars: dict
    budgets: dict
    groups: tuple
    agents: tuple
    references: tuple

    def budget_names(self) -> list[str]:
        return sorted(set(self.budgets) | {"paper"})

    def resolved_vars(self, budget: str, overrides: Mapping[str, Any] | None = None) -> dict:
        if budget not in self.budgets and budget != "paper":
            raise ConfigError(f"experiment {self.name!r} has no budget {budget!r}; "
                              f"budgets: {', '.join(self.budget_names())}")
        out = dict(self.vars)
        out.update(self.budgets.get(budget, {}))
        for k, v in (overrides or {}).items():
            out[k] = v
        return out

    def to_dict(self) -> dict:
        return {
            "name": self.name, "source": self.source, "title": self.title, "paper": self.paper,
            "description": self.description, "reports": list(self.reports), "x": self.x, "x_label": self.x_label,
            "metric": self.metric, "mode": self.mode, "record": list(self.record), "cost": self.cost,
            "seed": self.seed, "tuned": self.tuned, "tune_global": self.tune_global,
            "groups": [{"name": g.name, "env": g.env, "paper": g.paper} for g in self.groups],
            "agents": [{"name": a.name, "spec": a.spec, "grid": a.grid} for a in self.agents],
            "references": [attrs.asdict(r) for r in self.references],
        }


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

    @classmethod
    def from_dict(cls, d: Mapping) -> "Cell":
        d = dict(d)
        d["record"] = tuple(d.get("record", ()))
        return cls(**d)

    def fingerprint(self) -> dict:
        """What a finished record must match for its run to count as done."""
        return {"env_spec": self.env_spec, "agent_spec": self.agent_spec, "episodes": self.episodes,
                "steps": self.steps, "cost": self.cost, "seed": self.seed, "mode": self.mode}


# --- loading --------------------------------------------------------------------------------
def shipped_experiments() -> dict[str, Path]:
    """The experiment files shipped with arlkit, by name."""
    root = resources.files("arlkit.experiments") / "specs"
    out = {}
    for entry in root.iterdir():
        if entry.name.endswith(".toml"):
            out[entry.name[:-5]] = Path(str(entry))
    return dict(sorted(out.items()))


def experiment_path(name_or_path: str | Path) -> Path:
    """A shipped experiment's file, or the path itself if it names a ``.toml`` file."""
    text = str(name_or_path)
    p = Path(text)
    if text.endswith(".toml") or p.is_file():
        if not p.is_file():
            raise ConfigError(f"experiment file {text!r} does not exist")
        return p
    shipped = shipped_experiments()
    if text not in shipped:
        raise ConfigError(f"unknown experiment {text!r}; shipped experiments: {', '.join(shipped)} "
                          f"(or give the path of a .toml file)")
    return shipped[text]


def _fail(where: str, msg: str):
    raise ConfigError(f"{where}: {msg}")


_TOP_KEYS = {"name", "title", "paper", "description", "report", "x", "x_label", "metric", "mode", "record", "cost",
             "seed", "tuned", "tune", "chunk_sims", "vars", "budgets", "groups", "agents", "references"}
_GROUP_KEYS = {"name", "env", "grid", "runs", "agents", "episodes", "steps", "cost", "paper"}
_AGENT_KEYS = {"name", "spec", "grid"}
_REF_KEYS = {"label", "slope", "intercept", "groups"}


def _check_keys(where, table, allowed):
    if not isinstance(table, dict):
        _fail(where, f"must be a table, got {type(table).__name__}")
    extra = sorted(set(table) - allowed)
    if extra:
        _fail(where, f"unknown key {extra[0]!r}; allowed: {', '.join(sorted(allowed))}")


def _name(where, value, what="name"):
    if not isinstance(value, str) or not value.strip() or not _NAME_OK.match(value):
        _fail(where, f"{what} must be a non-empty string without '|', '/' or '\\', got {value!r}")
    return value.strip()


def load_experiment(name_or_path: str | Path) -> Experiment:
    """Read and validate an experiment file (a shipped name such as ``fig3`` or a path)."""
    path = experiment_path(name_or_path)
    where = str(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{where}: not valid TOML: {err}") from None
    return experiment_from_dict(data, source=where)


def experiment_from_dict(data: Mapping, source: str = "<dict>") -> Experiment:
    where = source
    _check_keys(where, dict(data), _TOP_KEYS)
    name = _name(where, data.get("name"), "name")
    reports = data.get("report", ["table"])
    if isinstance(reports, str):
        reports = [reports]
    for r in reports:
        if r not in REPORT_KINDS:
            _fail(where, f"report {r!r} is not one of {', '.join(REPORT_KINDS)}")
    mode = data.get("mode", "run")
    if mode not in MODES:
        _fail(where, f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    record = data.get("record", [])
    if isinstance(record, str):
        record = [record]
    for r in record:
        if r not in RECORDABLE:
            _fail(where, f"record: {r!r} is not one of {', '.join(RECORDABLE)}")
    metric = data.get("metric", "return")
    if metric not in ("return", "earned", "queries"):
        _fail(where, f"metric must be return, earned or queries, got {metric!r}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        _fail(where, f"seed must be an integer >= 0, got {seed!r}")
    cost = data.get("cost")
    if cost is not None and (isinstance(cost, bool) or not isinstance(cost, (int, float)) or cost < 0):
        _fail(where, f"cost must be a number >= 0, got {cost!r}")
    vars_ = data.get("vars", {})
    _check_keys(f"{where} [vars]", vars_, set(vars_))
    budgets = data.get("budgets", {})
    if not isinstance(budgets, dict):
        _fail(where, "budgets must be a table of tables ([budgets.small] ...)")
    for bname, b in budgets.items():
        if not isinstance(b, dict):
            _fail(where, f"[budgets.{bname}] must be a table of variable overrides")
        unknown = sorted(set(b) - set(vars_))
        if unknown:
            _fail(f"{where} [budgets.{bname}]", f"{unknown[0]!r} is not a variable defined in [vars]")
    tune = data.get("tune", {})
    _check_keys(f"{where} [tune]", tune, {"global"})

    groups = []
    raw_groups = data.get("groups", [])
    if not isinstance(raw_groups, list) or not raw_groups:
        _fail(where, "needs at least one [[groups]] entry (an environment)")
    for i, g in enumerate(raw_groups):
        gw = f"{where} [[groups]] #{i + 1}"
        _check_keys(gw, g, _GROUP_KEYS)
        gname = _name(gw, g.get("name"), "name")
        if not isinstance(g.get("env"), str) or not g["env"].strip():
            _fail(gw, "env must be an environment spec string such as 'late-fork:n=4'")
        grid = g.get("grid", {})
        _check_keys(f"{gw} grid", grid, set(grid))
        agents = g.get("agents")
        if agents is not None and (not isinstance(agents, list) or not all(isinstance(a, str) for a in agents)):
            _fail(gw, "agents must be a list of agent names")
        paper = g.get("paper", {})
        _check_keys(f"{gw} paper", paper, set(paper))
        if g.get("episodes") is not None and g.get("steps") is not None:
            _fail(gw, "give episodes or steps, not both")
        groups.append(Group(name=gname, env=g["env"].strip(), grid=dict(grid), runs=g.get("runs", 1),
                            agents=tuple(agents) if agents is not None else None, episodes=g.get("episodes"),
                            steps=g.get("steps"), cost=g.get("cost"), paper=dict(paper)))
    if len({g.name for g in groups}) != len(groups):
        _fail(where, "group names must be unique")

    agents = []
    raw_agents = data.get("agents", [])
    if not isinstance(raw_agents, list) or not raw_agents:
        _fail(where, "needs at least one [[agents]] entry")
    for i, a in enumerate(raw_agents):
        aw = f"{where} [[agents]] #{i + 1}"
        _check_keys(aw, a, _AGENT_KEYS)
        aname = _name(aw, a.get("name"), "name")
        if not isinstance(a.get("spec"), str) or not a["spec"].strip():
            _fail(aw, "spec must be an agent spec string such as 'first-n:n=3'")
        grid = a.get("grid", {})
        _check_keys(f"{aw} grid", grid, set(grid))
        agents.append(AgentEntry(name=aname, spec=a["spec"].strip(), grid=dict(grid)))
    names = [a.name for a in agents]
    if len(set(names)) != len(names):
        _fail(where, "agent names must be unique")
    for g in groups:
        for a in g.agents or ():
            if a not in names:
                _fail(where, f"group {g.name!r} lists agent {a!r}, which no [[agents]] entry defines "
                             f"(agents: {', '.join(names)})")
        for k in g.grid:
            for a in agents:
                if k in a.grid:
                    _fail(where, f"grid variable {k!r} is in both group {g.name!r} and agent {a.name!r}")

    refs = []
    for i, r in enumerate(data.get("references", [])):
        rw = f"{where} [[references]] #{i + 1}"
        _check_keys(rw, r, _REF_KEYS)
        if not isinstance(r.get("label"), str):
            _fail(rw, "label must be a string")
        for k in ("slope", "intercept"):
            if isinstance(r.get(k, 0.0), bool) or not isinstance(r.get(k, 0.0), (int, float)):
                _fail(rw, f"{k} must be a number")
        refs.append(Reference(label=r["label"], slope=float(r.get("slope", 0.0)),
                              intercept=float(r.get("intercept", 0.0)),
                              groups=tuple(r["groups"]) if r.get("groups") is not None else None))

    x = data.get("x")
    if "curve" in reports and not x:
        _fail(where, "report 'curve' needs x = the grid variable on the x-axis")
    tune_global = tune.get("global")
    if "tune" in reports:
        if tune_global is None:
            _fail(where, "report 'tune' needs [tune] global = the group whose best settings apply everywhere")
        if tune_global not in {g.name for g in groups}:
            _fail(where, f"[tune] global = {tune_global!r} is not a group name")
    return Experiment(
        name=name, source=source, title=str(data.get("title", name)), paper=str(data.get("paper", "")),
        description=str(data.get("description", "")).strip(), reports=tuple(reports), x=x,
        x_label=data.get("x_label"), metric=metric,
        mode=mode, record=tuple(record), cost=float(cost) if cost is not None else None, seed=seed,
        tuned=data.get("tuned"), tune_global=tune_global, chunk_sims=data.get("chunk_sims", 0),
        vars=dict(vars_), budgets={k: dict(v) for k, v in budgets.items()}, groups=tuple(groups),
        agents=tuple(agents), references=tuple(refs))


# --- substitution ---------------------------------------------------------------------------
def _lookup(name: str, scopes: list[Mapping], where: str):
    for scope in scopes:
        if name in scope:
            return scope[name]
    known = sorted({k for s in scopes for k in s})
    raise ConfigError(f"{where}: unknown variable {{{name}}}; defined: {', '.join(known) or '(none)'}")


def substitute(value: Any, scopes: list[Mapping], where: str) -> Any:
    """Fill ``{name}`` placeholders; ``"{name}"`` alone keeps the variable's type."""
    if isinstance(value, list):
        return [substitute(v, scopes, where) for v in value]
    if not isinstance(value, str):
        return value
    whole = _PLACEHOLDER.fullmatch(value.strip())
    if whole:
        return substitute(_lookup(whole.group(1), scopes, where), scopes, where)

    def repl(m):
        v = _lookup(m.group(1), scopes, where)
        if isinstance(v, (list, dict)):
            raise ConfigError(f"{where}: {{{m.group(1)}}} is a list and cannot be part of a string")
        return _fmt(v)

    return _PLACEHOLDER.sub(repl, value)


def _fmt(v: Any) -> str:
    """How a value appears in a spec string or a run key: ``3``, ``0.5``, ``true``, ``word``."""
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    return json.dumps(v)


_RANGE = re.compile(r"^range\(\s*(-?\d+)\s*(?:,\s*(-?\d+)\s*)?\)$")


def _grid_values(raw: Any, scopes, where) -> list:
    v = substitute(raw, scopes, where)
    if isinstance(v, str):
        m = _RANGE.match(v.strip())
        if m:
            a, b = (int(m.group(1)), int(m.group(2))) if m.group(2) is not None else (0, int(m.group(1)))
            return list(range(a, b))
        return [v]
    if isinstance(v, list):
        if not v:
            _fail(where, "a grid list must not be empty")
        return v
    return [v]


def _int_or_none(v, where, what, minimum=1):
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        _fail(where, f"{what} must be an integer >= {minimum}, got {v!r}")
    return v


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
    m = re.search(r"(?:^|[:,])sims=(\d+)", agent_spec)
    sims = int(m.group(1)) if m else 0
    return (1 if mode == "first-decision" else max(horizon, 1)) * (1.0 + sims)


def plan(exp: Experiment, budget: str = "paper", *, overrides: Mapping[str, Any] | None = None,
         tuned: Mapping | None = None, agents: list[str] | None = None,
         groups: list[str] | None = None) -> list[Cell]:
    """Expand ``exp`` for ``budget`` into one :class:`Cell` per run, in a stable order.

    ``tuned`` is a tuned-hyperparameter mapping (``{"params": {...}, "per_group": {...}}``)
    consulted before ``[vars]``; ``agents``/``groups`` keep only those names.
    """
    from arlkit.registry import get_registry

    vars_ = exp.resolved_vars(budget, overrides)
    tuned = tuned or {}
    tuned_params = dict(tuned.get("params", {}))
    per_group = dict(tuned.get("per_group", {}))
    names = [a.name for a in exp.agents]
    for sel, what, known in ((agents, "agent", names), (groups, "group", [g.name for g in exp.groups])):
        for s in sel or ():
            if s not in known:
                raise ConfigError(f"--{what}s: {exp.name} has no {what} {s!r}; {what}s: {', '.join(known)}")
    chunk_sims = substitute(exp.chunk_sims, [vars_], f"{exp.source} chunk_sims")
    chunk_sims = _int_or_none(chunk_sims, exp.source, "chunk_sims", 0) or 0
    cells: list[Cell] = []
    seen: set[str] = set()
    for g in exp.groups:
        if groups and g.name not in groups:
            continue
        gw = f"{exp.source} group {g.name!r}"
        base = [vars_]
        gvals = {k: _grid_values(v, base, f"{gw} grid.{k}") for k, v in g.grid.items()}
        runs = _int_or_none(substitute(g.runs, base, f"{gw} runs"), gw, "runs", 1)
        group_agents = [a for a in exp.agents if (g.agents is None or a.name in g.agents)
                        and (not agents or a.name in agents)]
        for gpoint_vals in itertools.product(*gvals.values()):
            gpoint = dict(zip(gvals, gpoint_vals))
            gscopes = [gpoint, per_group.get(g.name, {}), tuned_params, vars_]
            env_spec = substitute(g.env, gscopes, f"{gw} env")
            episodes = _int_or_none(substitute(gpoint.get("episodes", g.episodes), gscopes, f"{gw} episodes"),
                                    gw, "episodes")
            steps = _int_or_none(substitute(gpoint.get("steps", g.steps), gscopes, f"{gw} steps"), gw, "steps")
            if episodes is not None and steps is not None:
                _fail(gw, "give episodes or steps, not both")
            cost = substitute(gpoint.get("cost", g.cost if g.cost is not None else exp.cost), gscopes, f"{gw} cost")
            if cost is not None and (isinstance(cost, bool) or not isinstance(cost, (int, float)) or cost < 0):
                _fail(gw, f"cost must be a number >= 0, got {cost!r}")
            for a in group_agents:
                aw = f"{exp.source} agent {a.name!r}"
                avals = {k: _grid_values(v, gscopes, f"{aw} grid.{k}") for k, v in a.grid.items()}
                for apoint_vals in itertools.product(*avals.values()):
                    apoint = dict(zip(avals, apoint_vals))
                    scopes = [apoint] + gscopes
                    agent_spec = substitute(a.spec, scopes, f"{aw} spec")
                    point = {**gpoint, **apoint}
                    for rep in range(runs):
                        key = run_key(g.name, a.name, point, rep)
                        if key in seen:
                            _fail(exp.source, f"two runs share the key {key!r}")
                        seen.add(key)
                        cells.append(Cell(
                            key=key, experiment=exp.name, group=g.name, agent=a.name, point=point,
                            group_point=gpoint, rep=rep, seed=run_seed(exp.name, exp.seed, g.name, gpoint, rep),
                            env_spec=env_spec, agent_spec=agent_spec, episodes=episodes, steps=steps,
                            cost=float(cost) if cost is not None else None, mode=exp.mode, record=exp.record,
                            chunk_sims=chunk_sims, weight=0.0))
    if not cells:
        raise ConfigError(f"{exp.name}: the selection leaves no runs")
    # Validate every distinct spec once, before any run starts, and weigh runs for the ETA.
    reg = get_registry()
    horizons: dict[tuple, int] = {}
    checked_agents: set[str] = set()
    out = []
    for c in cells:
        pk = (c.env_spec, c.episodes, c.steps, c.cost)
        if pk not in horizons:
            from arlkit import make_problem

            try:
                horizons[pk] = make_problem(c.env_spec, episodes=c.episodes, steps=c.steps, cost=c.cost).horizon
            except ConfigError as err:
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
