"""What every report kind uses: the numbers' formats, statistics, the records organised by
group and series (:class:`Index`), what a report needs to know of its experiment
(:class:`ReportSpec`), and matplotlib figure helpers."""

from __future__ import annotations

import json
import math
import re
from collections import OrderedDict, defaultdict
from typing import Any

import attrs
import numpy as np

__all__ = ["ReportSpec", "Section", "Index", "stats", "fmt_sd", "fmt_mean_sd", "parse_paper_value",
           "point_label", "series_label", "sort_key", "figure", "legend"]


@attrs.frozen
class Section:
    """One report kind's output.

    markdown: the lines of its part of ``report.md`` (heading included).
    data: its numbers (written to ``report.json``; figures and recordings read them).
    notes: sentences printed after the report (e.g. why a figure is missing).
    files: ``{file name: JSON-able value}`` written beside the report (``tuned.json``).
    """

    markdown: list
    data: dict
    notes: tuple = ()
    files: dict = attrs.field(factory=dict)


@attrs.frozen
class ReportSpec:
    """What a report needs to know of its experiment (from ``experiment.json``, or guessed
    from the records when that file is missing).

    name, title, paper, description: the header. reports: the kinds to render. x, x_label:
    a curve's x variable and label. metric: return, earned or queries. tune_global: a tune
    report's global group. groups: ``((name, {agent: paper value}), ...)`` in file order.
    agents: ``((name, grid keys), ...)`` in file order. references: ``({label, slope,
    intercept, groups}, ...)``.
    """

    name: str
    title: str
    paper: str = ""
    description: str = ""
    reports: tuple = ("table",)
    x: str | None = None
    x_label: str | None = None
    metric: str = "return"
    tune_global: str | None = None
    groups: tuple = ()
    agents: tuple = ()
    references: tuple = ()

    @classmethod
    def from_experiment(cls, exp) -> "ReportSpec":
        return cls(name=exp.name, title=exp.title, paper=exp.paper, description=exp.description,
                   reports=tuple(exp.reports), x=exp.x, x_label=exp.x_label, metric=exp.metric,
                   tune_global=exp.tune_global,
                   groups=tuple((g.name, dict(g.paper)) for g in exp.groups),
                   agents=tuple((a.name, tuple(a.grid)) for a in exp.agents),
                   references=tuple({"label": r.label, "slope": r.slope, "intercept": r.intercept,
                                     "groups": list(r.groups) if r.groups is not None else None}
                                    for r in exp.references))


# --- numbers --------------------------------------------------------------------------------
def fmt_sd(sd: float) -> str:
    if not math.isfinite(sd):
        return "-"
    return f"{sd:.0f}" if abs(sd) >= 10 else f"{sd:.1f}"


def fmt_mean_sd(mean: float, sd: float) -> str:
    """Table 1's style: ``60.2[8.8]``, ``48.5[17]``."""
    if not math.isfinite(mean):
        return "-"
    return f"{mean:.1f}[{fmt_sd(sd)}]"


_PAPER = re.compile(r"^\s*(-?[\d.]+)\s*(?:\[\s*([\d.]+)\s*\])?\s*$")


def parse_paper_value(text: Any) -> tuple[float, float] | None:
    """``"60.2[8.8]"`` -> ``(60.2, 8.8)``; a bare number gives SD ``nan``; None if unreadable."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return (float(text), float("nan")) if math.isfinite(text) else None
    m = _PAPER.match(str(text))
    if not m:
        return None
    try:
        return float(m.group(1)), float(m.group(2)) if m.group(2) else float("nan")
    except ValueError:  # "1.2.3"
        return None


def stats(values) -> dict:
    """``{"mean", "sd", "se", "n"}`` of the non-None values (sample SD; NaN with one value).
    A sum beyond float64 gives NaN (shown as ``-``), never a warning."""
    a = np.asarray([v for v in values if v is not None], dtype=np.float64)
    n = int(a.size)
    if n == 0:
        return {"mean": float("nan"), "sd": float("nan"), "se": float("nan"), "n": 0}
    with np.errstate(all="ignore"):
        mean = float(a.mean())
        sd = float(a.std(ddof=1)) if n > 1 else float("nan")  # one run: no SD
    if not math.isfinite(mean):
        mean = sd = float("nan")
    return {"mean": mean, "sd": sd, "se": sd / math.sqrt(n) if n > 1 else float("nan"), "n": n}


def point_label(point: dict) -> str:
    return " ".join(f"{k}={v}" for k, v in point.items())


def series_label(agent: str, apoint: dict) -> str:
    return f"{agent} {point_label(apoint)}".strip()


def sort_key(value) -> tuple:
    """Orders grid values of mixed kinds: numbers by value, then strings."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (0, float(value), "")
    return (1, 0.0, str(value))


# --- the records, organised ------------------------------------------------------------------
class Index:
    """Records organised by group, series (agent + hyperparameters) and x, in an order that
    depends only on the records (not on the order in which they were written)."""

    def __init__(self, spec: ReportSpec, records: list[dict]):
        self.spec = spec
        self.group_order = [name for name, _ in spec.groups]
        self.agent_order = [name for name, _ in spec.agents]
        self.group_vars = defaultdict(set)
        for r in records:
            self.group_vars[r["group"]].update(r.get("group_point") or {})
        agent_grid_keys = {name: set(keys) for name, keys in spec.agents}
        for r in records:
            if r.get("group_point") is None:  # older records: the point minus the agent's grid keys
                keys = agent_grid_keys.get(r["agent"], set())
                self.group_vars[r["group"]].update(k for k in r.get("point", {}) if k not in keys)
        for r in records:
            if r["group"] not in self.group_order:
                self.group_order.append(r["group"])
            if r["agent"] not in self.agent_order:
                self.agent_order.append(r["agent"])
        # Records arrive in the order runs finished, which depends on the workers; sorted
        # here, every table row, panel and mean is the same whoever ran them.
        gpos = {g: i for i, g in enumerate(self.group_order)}
        apos = {a: i for i, a in enumerate(self.agent_order)}
        self.records = sorted(records, key=lambda r: (
            gpos[r["group"]], apos[r["agent"]],
            tuple((k, sort_key(v)) for k, v in sorted((r.get("point") or {}).items())),
            r.get("rep") if isinstance(r.get("rep"), int) and not isinstance(r.get("rep"), bool) else 0, r["key"]))

    def paper(self, group: str) -> dict:
        return dict(self.spec.groups).get(group, {})

    def groups(self) -> list[str]:
        present = {r["group"] for r in self.records}
        return [g for g in self.group_order if g in present]

    def agent_point(self, rec: dict) -> dict:
        return {k: v for k, v in rec.get("point", {}).items() if k not in self.group_vars[rec["group"]]}

    def series(self, group: str | None = None) -> "OrderedDict[tuple, list[dict]]":
        """``(group, agent, apoint-json) -> records``, in file order of agents."""
        out: dict[tuple, list[dict]] = {}
        for r in self.records:
            if group is not None and r["group"] != group:
                continue
            ap = self.agent_point(r)
            out.setdefault((r["group"], r["agent"], json.dumps(ap, sort_keys=False)), []).append(r)
        order = {a: i for i, a in enumerate(self.agent_order)}
        gorder = {g: i for i, g in enumerate(self.group_order)}
        return OrderedDict(sorted(out.items(), key=lambda kv: (gorder.get(kv[0][0], 1e9),
                                                               order.get(kv[0][1], 1e9))))


# --- figures --------------------------------------------------------------------------------
def figure(n_panels: int, width=5.0, height=3.6):
    """A matplotlib figure (no pyplot state) with ``n_panels`` axes, up to 3 a row."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n_panels = max(n_panels, 1)
    cols = min(n_panels, 3)
    rows = -(-n_panels // cols)
    fig = Figure(figsize=(width * cols, height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(rows, cols, i + 1) for i in range(n_panels)]
    return fig, axes


def legend(ax, size):
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=size)
