"""Experiment files: declarative TOML descriptions of a set of runs.

An experiment file names groups (environments, each with an optional parameter grid),
agents (specs, each with an optional hyperparameter grid), the number of repeated runs,
and the report to draw. Every scalable quantity is a *variable*: ``[vars]`` holds the
paper's setting and ``[budgets.NAME]`` overrides some of them. Strings may use
``{name}`` placeholders; a value that is exactly ``"{name}"`` takes the variable's value
unchanged (a list, a number). The format is documented in ``docs/experiments.md``.

The file model is attrs classes (:class:`Experiment`, :class:`Group`, :class:`AgentEntry`,
:class:`Reference`) whose scalar fields are :func:`arlkit.params.param` fields and whose
tables and lists use :func:`arlkit.experiments.fields.table_field`, which keeps ``param()``'s metadata and message
(``FIELD must be ALLOWED, got VALUE``); :func:`build` turns a table into a class and
prefixes every message with where in the file it is. :func:`load_experiment` reads and
validates a file; :func:`arlkit.experiments.plan.plan` expands it into runs.
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import attrs

from arlkit.errors import ConfigError
from arlkit.experiments.fields import (MAX_INT, NAME_TEXT, as_tuple, bad_choice, choices_tuple, int_or_template,
                                       is_grid_value, is_name, is_scalar, is_var_value, name_field, names_tuple, or_none,
                                       short_repr, table_field, table_of)
from arlkit.experiments.files import key_text, read_text
from arlkit.experiments.reports import KINDS as _KINDS
from arlkit.params import param

__all__ = ["Experiment", "Group", "AgentEntry", "Reference", "load_experiment", "experiment_from_dict",
           "shipped_experiments", "experiment_path", "build", "check_data",
           "REPORT_KINDS", "MODES", "METRICS", "RECORDABLE"]

#: The report kinds: the modules of :mod:`arlkit.experiments.reports`.
REPORT_KINDS = tuple(_KINDS)
MODES = ("run", "first-decision")
METRICS = ("return", "earned", "queries")
RECORDABLE = ("queried", "actions", "states", "rewards")

#: Deepest nesting of tables and lists accepted in an input file.
MAX_DEPTH = 16


# --- the file model -------------------------------------------------------------------------
@attrs.frozen
class Group:
    """A row of a table or a panel of a figure: one environment spec and its grid.

    name: the label (required). env: the environment spec template (required).
    grid: ``{variable: values}`` ({}): every combination is run. runs: repeats per grid
    point (1, or a ``"{variable}"``). agents: only these agent labels (None: all).
    episodes / steps / cost: the horizon and query cost (None: the environment's).
    paper: ``{agent: "mean[SD]"}`` ({}): the paper's values shown beside ours.
    """

    component_name = "group"
    required = ("name", "env")
    name: str = name_field("the row or panel label")
    env: str = table_field(None, "the environment spec template", lambda v: isinstance(v, str) and bool(v.strip()),
                           "an environment spec string such as 'late-fork:n=4'")
    grid: dict = table_field(dict, "grid variables and their values", table_of(is_grid_value),
                             "a table of variable = value, list of values or 'range(A, B)'")
    runs: Any = table_field(1, "repeats per grid point", int_or_template(1),
                            "an integer >= 1 or a '{variable}' string")
    agents: tuple | None = table_field(None, "only these agents", or_none(names_tuple), "a list of agent names",
                                       converter=lambda v: tuple(v) if isinstance(v, list) else v)
    episodes: Any = table_field(None, "episodes", or_none(int_or_template(1)), "an integer >= 1 or a '{variable}' string")
    steps: Any = table_field(None, "steps", or_none(int_or_template(1)), "an integer >= 1 or a '{variable}' string")
    cost: Any = table_field(None, "query cost", or_none(lambda v: isinstance(v, str) or (
        is_scalar(v) and not isinstance(v, (bool, str)) and v >= 0)), "a number >= 0 or a '{variable}' string")
    paper: dict = table_field(dict, "the paper's values by agent", table_of(
        lambda v: is_scalar(v) and not isinstance(v, bool)), "a table of agent = \"mean[SD]\" (or a number)")


@attrs.frozen
class AgentEntry:
    """One agent: a label, a spec template and an optional hyperparameter grid.

    name: the label in reports (required). spec: the agent spec template (required).
    grid: ``{variable: values}`` ({}): one series per setting.
    """

    component_name = "agent"
    required = ("name", "spec")
    name: str = name_field("the label in reports")
    spec: str = table_field(None, "the agent spec template", lambda v: isinstance(v, str) and bool(v.strip()),
                            "an agent spec string such as 'first-n:n=3'")
    grid: dict = table_field(dict, "hyperparameter grid", table_of(is_grid_value),
                             "a table of variable = value, list of values or 'range(A, B)'")


@attrs.frozen
class Reference:
    """A straight reference line ``slope * x + intercept`` drawn on curve reports.

    label: the legend text (required). slope, intercept: the line (0.0, 0.0).
    groups: only on these groups' panels (None: all).
    """

    component_name = "reference"
    required = ("label",)
    label: str = table_field(None, "the legend text", lambda v: isinstance(v, str) and len(v) <= 200,
                             "a string of at most 200 characters")
    slope: float = param(0.0, "the slope")
    intercept: float = param(0.0, "the intercept")
    groups: tuple | None = table_field(None, "only on these groups", or_none(names_tuple), "a list of group names",
                                       converter=lambda v: tuple(v) if isinstance(v, list) else v)


@attrs.frozen
class Experiment:
    """An experiment file, validated.

    name: used in seeds and output file names (required). source: the file it came from.
    title (name), paper (""), description (""): shown in the report.
    reports (("table",)): the report kinds. x (None): a curve's x-axis grid variable;
    x_label (None). metric ("return"): return, earned or queries. mode ("run"): run or
    first-decision. record (()): per-step arrays to store. cost (None): the query cost.
    seed (0): mixed into every run's seed. tuned (None): the experiment whose tuned.json
    fills placeholders. tune_global (None): a tune report's global group. chunk_sims (0):
    simulations between root snapshots (first-decision). vars ({}), budgets ({}): the
    variables and each budget's overrides. groups, agents (at least one each), references.
    """

    component_name = "experiment"
    required = ("name",)
    name: str = name_field("the experiment's name")
    source: str = param("<dict>", "the file it was read from")
    title: str = param("", "the report's title")
    paper: str = param("", "what it reproduces")
    description: str = param("", "free text at the top of the report")
    reports: tuple = table_field(("table",), "the report kinds", choices_tuple(REPORT_KINDS),
                                 "a list of " + ", ".join(REPORT_KINDS), converter=as_tuple,
                                 explain=bad_choice(REPORT_KINDS))
    x: str | None = param(None, "a curve's x-axis variable", kind=str, optional=True)
    x_label: str | None = param(None, "the x-axis label", kind=str, optional=True)
    metric: str = param("return", "the reported quantity", choices=METRICS)
    mode: str = param("run", "whole runs or only the first decision", choices=MODES)
    record: tuple = table_field((), "per-step arrays to store", choices_tuple(RECORDABLE),
                                "a list of " + ", ".join(RECORDABLE), converter=as_tuple,
                                explain=bad_choice(RECORDABLE))
    cost: float | None = param(None, "the query cost of every group", kind=float, ge=0, optional=True)
    seed: int = param(0, "the base seed", kind=int, ge=0, le=MAX_INT)
    tuned: str | None = table_field(None, "the tune experiment read", or_none(is_name), NAME_TEXT)
    tune_global: str | None = table_field(None, "the tune report's global group", or_none(is_name), NAME_TEXT)
    chunk_sims: Any = table_field(0, "simulations between root snapshots", int_or_template(0),
                                  "an integer >= 0 or a '{variable}' string")
    vars: dict = table_field(dict, "the variables", table_of(is_var_value),
                             "a table of variable = value (a string, number, boolean or list of those)")
    budgets: dict = table_field(dict, "each budget's overrides", table_of(table_of(is_var_value)),
                                "a table of [budgets.NAME] tables of variable = value")
    groups: tuple = ()
    agents: tuple = ()
    references: tuple = ()

    def __attrs_post_init__(self):
        if not self.title:
            object.__setattr__(self, "title", self.name)

    def budget_names(self) -> list[str]:
        return sorted(set(self.budgets) | {"paper"})

    def resolved_vars(self, budget: str, overrides: Mapping[str, Any] | None = None) -> dict:
        """``[vars]`` with the budget's and then the ``--set`` overrides applied."""
        if budget not in self.budgets and budget != "paper":
            raise ConfigError(f"experiment {self.name!r} has no budget {budget!r}; "
                              f"budgets: {', '.join(self.budget_names())}")
        out = dict(self.vars)
        out.update(self.budgets.get(budget, {}))
        for k, v in (overrides or {}).items():
            if k not in self.vars:
                known = ", ".join(key_text(v) for v in sorted(self.vars)) or "(none)"
                raise ConfigError(f"--set {key_text(k)}: experiment {self.name!r} has no variable {k!r}; "
                                  f"variables: {known}")
            if not is_var_value(v):
                raise ConfigError(f"--set {key_text(k)}: a value must be a string, number, boolean or list of those, "
                                  f"got {short_repr(v)}")
            out[k] = v
        return out

    def to_dict(self) -> dict:
        """The experiment as the table it was read from (``experiment_from_dict`` reads it back)."""
        def group(g: Group):
            d = {"name": g.name, "env": g.env, "grid": dict(g.grid), "runs": g.runs, "paper": dict(g.paper)}
            for k in ("episodes", "steps", "cost"):
                if getattr(g, k) is not None:
                    d[k] = getattr(g, k)
            if g.agents is not None:
                d["agents"] = list(g.agents)
            return d

        def ref(r: Reference):
            d = {"label": r.label, "slope": r.slope, "intercept": r.intercept}
            if r.groups is not None:
                d["groups"] = list(r.groups)
            return d

        out = {"name": self.name, "title": self.title, "paper": self.paper, "description": self.description,
               "report": list(self.reports), "metric": self.metric, "mode": self.mode, "record": list(self.record),
               "seed": self.seed, "chunk_sims": self.chunk_sims, "vars": dict(self.vars),
               "budgets": {k: dict(v) for k, v in self.budgets.items()},
               "groups": [group(g) for g in self.groups],
               "agents": [{"name": a.name, "spec": a.spec, "grid": dict(a.grid)} for a in self.agents],
               "references": [ref(r) for r in self.references]}
        for k in ("x", "x_label", "cost", "tuned"):
            if getattr(self, k) is not None:
                out[k] = getattr(self, k)
        if self.tune_global is not None:
            out["tune"] = {"global": self.tune_global}
        return out


# --- building classes from tables ------------------------------------------------------------
def build(cls, table: Any, where: str, *, rename: Mapping[str, str] | None = None, **extra):
    """``cls(**table)`` with every problem reported as ``where: ...`` in one line: a value
    that is not a table, unknown keys (naming the allowed ones), missing required keys (the
    class's ``required``) and every field's own validation. ``rename`` maps a field to the
    key that spells it in the file; ``extra`` fields are set here, not read from the table."""
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: must be a table, got {short_repr(table)}")
    rename = dict(rename or {})
    to_field = {rename.get(a.name, a.name): a.name for a in attrs.fields(cls) if a.name not in extra}
    unknown = sorted(str(k) for k in table if k not in to_field)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; allowed: {', '.join(sorted(to_field))}")
    missing = [rename.get(n, n) for n in getattr(cls, "required", ()) if rename.get(n, n) not in table]
    if missing:
        raise ConfigError(f"{where}: missing key {missing[0]!r}")
    values = {to_field[k]: v for k, v in table.items()}
    values.update(extra)
    try:
        return cls(**values)
    except ConfigError as err:
        msg = str(err)
        owner = getattr(cls, "component_name", cls.__name__)
        if msg.startswith(f"{owner}: "):
            msg = msg[len(owner) + 2:]
        for field, key in rename.items():
            if msg.startswith(f"{field} "):
                msg = key + msg[len(field):]
        raise ConfigError(f"{where}: {msg.replace(' (or auto)', '')}") from None
    except (TypeError, ValueError, OverflowError) as err:  # a converter met a value of the wrong kind
        raise ConfigError(f"{where}: {str(err).splitlines()[0]}") from None


def check_data(data: Any, where: str, path: str = "", depth: int = 0):
    """Refuse what no field accepts, before any field sees it: nesting deeper than
    ``MAX_DEPTH``, integers beyond 64 bits, NaN and infinities."""
    if depth > MAX_DEPTH:
        raise ConfigError(f"{where}: {path or 'the file'} is nested more than {MAX_DEPTH} levels deep")
    if isinstance(data, dict):
        for k, v in data.items():
            check_data(v, where, f"{path}.{key_text(k)}" if path else key_text(k), depth + 1)
    elif isinstance(data, list):
        for i, v in enumerate(data):
            check_data(v, where, f"{path}[{i}]", depth + 1)
    elif isinstance(data, bool):
        return
    elif isinstance(data, int) and abs(data) > MAX_INT:
        raise ConfigError(f"{where}: {path} = {short_repr(data)} does not fit in 64 bits")
    elif isinstance(data, float) and not math.isfinite(data):
        raise ConfigError(f"{where}: {path} = {data} is not a finite number")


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
    if text.endswith(".toml") or p.exists():
        if not p.exists():
            raise ConfigError(f"experiment file {text!r} does not exist")
        return p
    shipped = shipped_experiments()
    if text not in shipped:
        raise ConfigError(f"unknown experiment {text!r}; shipped experiments: {', '.join(shipped)} "
                          f"(or give the path of a .toml file)")
    return shipped[text]


def load_experiment(name_or_path: str | Path) -> Experiment:
    """Read and validate an experiment file (a shipped name such as ``fig3`` or a path)."""
    path = experiment_path(name_or_path)
    where = str(path)
    text = read_text(path, "experiment file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{where}: not valid TOML: {str(err).splitlines()[0]}") from None
    except RecursionError:
        raise ConfigError(f"{where}: nested too deeply") from None
    except ValueError as err:  # an integer of thousands of digits
        raise ConfigError(f"{where}: {too_many_digits(err)}") from None
    return experiment_from_dict(data, source=where)


def too_many_digits(err: ValueError) -> str:
    """The message for Python's limit on integer digits (or ``err``'s own first line)."""
    text = (str(err).splitlines() or [""])[0]
    return "an integer has more digits than any valid value" if "integer string conversion" in text else text


def experiment_from_dict(data: Any, source: str = "<dict>") -> Experiment:
    """Validate an experiment given as a table (a parsed file, or ``Experiment.to_dict()``)."""
    where = source
    check_data(data, where)
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: an experiment must be a table, got {short_repr(data)}")
    top = dict(data)
    allowed = {"report" if a.name == "reports" else a.name for a in attrs.fields(Experiment)}
    allowed = (allowed - {"source", "tune_global"}) | {"tune"}
    unknown = sorted(str(k) for k in top if k not in allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; allowed: {', '.join(sorted(allowed))}")
    tune = top.pop("tune", {})
    if not isinstance(tune, dict) or set(tune) - {"global"}:
        raise ConfigError(f"{where} [tune]: must be a table with only the key 'global', got {short_repr(tune)}")
    raw_groups = top.pop("groups", None)
    raw_agents = top.pop("agents", None)
    raw_refs = top.pop("references", [])
    if not isinstance(raw_groups, list) or not raw_groups:
        raise ConfigError(f"{where}: needs at least one [[groups]] entry (an environment)")
    if not isinstance(raw_agents, list) or not raw_agents:
        raise ConfigError(f"{where}: needs at least one [[agents]] entry")
    if not isinstance(raw_refs, list):
        raise ConfigError(f"{where}: references must be a list of [[references]] tables")
    groups = tuple(build(Group, g, f"{where} [[groups]] #{i + 1}") for i, g in enumerate(raw_groups))
    agents = tuple(build(AgentEntry, a, f"{where} [[agents]] #{i + 1}") for i, a in enumerate(raw_agents))
    refs = tuple(build(Reference, r, f"{where} [[references]] #{i + 1}") for i, r in enumerate(raw_refs))
    exp = build(Experiment, top, where, rename={"reports": "report"}, source=source, groups=groups, agents=agents,
                references=refs, tune_global=tune.get("global"))
    _check_consistency(exp, where)
    return exp


def _check_consistency(exp: Experiment, where: str):
    """What no single field can check: names unique, references between tables."""
    gnames = [g.name for g in exp.groups]
    anames = [a.name for a in exp.agents]
    if len(set(gnames)) != len(gnames):
        raise ConfigError(f"{where}: group names must be unique")
    if len(set(anames)) != len(anames):
        raise ConfigError(f"{where}: agent names must be unique")
    for bname, b in exp.budgets.items():
        unknown = sorted(set(b) - set(exp.vars))
        if unknown:
            raise ConfigError(f"{where} [budgets.{key_text(bname)}]: {unknown[0]!r} is not a variable defined in "
                              f"[vars]")
    for g in exp.groups:
        if g.episodes is not None and g.steps is not None:
            raise ConfigError(f"{where} group {g.name!r}: give episodes or steps, not both")
        for a in g.agents or ():
            if a not in anames:
                raise ConfigError(f"{where}: group {g.name!r} lists agent {a!r}, which no [[agents]] entry defines "
                                  f"(agents: {', '.join(anames)})")
        for k in g.grid:
            for a in exp.agents:
                if k in a.grid:
                    raise ConfigError(f"{where}: grid variable {k!r} is in both group {g.name!r} and agent "
                                      f"{a.name!r}")
    if "curve" in exp.reports and not exp.x:
        raise ConfigError(f"{where}: report 'curve' needs x = the grid variable on the x-axis")
    if "tune" in exp.reports:
        if exp.tune_global is None:
            raise ConfigError(f"{where}: report 'tune' needs [tune] global = the group whose best settings apply "
                              f"everywhere")
        if exp.tune_global not in gnames:
            raise ConfigError(f"{where}: [tune] global = {exp.tune_global!r} is not a group name")
