"""Reports: Markdown tables, PNG figures and a Rerun recording from an experiment's JSONL.

:func:`write_report` reads ``runs.jsonl`` and the ``experiment.json`` written beside it
by ``arlkit reproduce`` and renders each report kind the experiment asks for:

* ``table``: one row per group, one column per agent, mean[SD] of the metric with the
  paper's number beside ours (Table 1).
* ``curve``: the metric against the grid variable ``x``, one line per group and agent,
  plus the experiment's straight reference lines (Figs. 3, 7, 8).
* ``query-prob``: the probability of querying at each real step (Figs. 4, 9).
* ``q-vs-sims``: the root's Q(query) and Q(no query) at the first step against the
  number of simulations (Fig. 5).
* ``scatter``: mean queries against mean return, one point per hyperparameter setting
  (Fig. 10).
* ``tune``: the grid search; writes ``tuned.json`` (the best setting of each agent on the
  ``[tune] global`` group, and per other group), which Table 1 reads.
"""

from __future__ import annotations

import json
import math
import re
from collections import OrderedDict, defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from arlkit.errors import ArlkitError

__all__ = ["write_report", "load_results", "aggregate", "parse_paper_value", "fmt_mean_sd"]


# --- loading --------------------------------------------------------------------------------
def load_results(path: str | Path) -> tuple[dict, list[dict], Path]:
    """``(meta, records, results_dir)`` from a results directory or its ``runs.jsonl``."""
    p = Path(path)
    if p.is_dir():
        jsonl = p / "runs.jsonl"
    elif p.suffix == ".jsonl" or p.is_file():
        jsonl = p
    else:
        raise ArlkitError(f"results {str(path)!r} not found (give a results directory or its runs.jsonl)")
    if not jsonl.is_file():
        raise ArlkitError(f"no runs.jsonl in {str(p)!r}: run 'arlkit reproduce' first")
    records, seen = [], set()
    lines = jsonl.read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if i == len(lines) - 1:
                continue  # a last line cut off by a crash
            raise ArlkitError(f"{jsonl}: line {i + 1} is not valid JSON") from None
        if rec.get("key") in seen:
            continue
        seen.add(rec.get("key"))
        records.append(rec)
    meta_path = jsonl.parent / "experiment.json"
    meta = json.loads(meta_path.read_text(encoding="utf-8")) if meta_path.is_file() else {}
    if not meta:
        name = records[0].get("experiment", jsonl.parent.name) if records else jsonl.parent.name
        mode = records[0].get("mode", "run") if records else "run"
        meta = {"experiment": {"name": name, "title": name, "reports": ["q-vs-sims" if mode == "first-decision"
                                                                          else "table"], "groups": [],
                               "agents": [], "references": [], "metric": "return"}}
    return meta, records, jsonl.parent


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
    """``"60.2[8.8]"`` -> ``(60.2, 8.8)``; a bare number gives SD ``nan``."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return float(text), float("nan")
    m = _PAPER.match(str(text))
    if not m:
        return None
    return float(m.group(1)), float(m.group(2)) if m.group(2) else float("nan")


def _stats(values) -> dict:
    a = np.asarray([v for v in values if v is not None], dtype=np.float64)
    n = int(a.size)
    if n == 0:
        return {"mean": float("nan"), "sd": float("nan"), "se": float("nan"), "n": 0}
    sd = float(a.std(ddof=1)) if n > 1 else float("nan")  # one run: no SD
    return {"mean": float(a.mean()), "sd": sd, "se": sd / math.sqrt(n) if n > 1 else float("nan"), "n": n}


def _agent_point(rec: dict, group_vars: set) -> dict:
    return {k: v for k, v in rec.get("point", {}).items() if k not in group_vars}


def _point_label(point: dict) -> str:
    return " ".join(f"{k}={v}" for k, v in point.items())


def _series_label(agent: str, apoint: dict) -> str:
    return f"{agent} {_point_label(apoint)}".strip()


class Index:
    """Records organised by group, series (agent + hyperparameters) and x."""

    def __init__(self, meta: dict, records: list[dict]):
        exp = meta.get("experiment", {})
        self.exp = exp
        self.group_order = [g["name"] for g in exp.get("groups", [])]
        self.agent_order = [a["name"] for a in exp.get("agents", [])]
        self.group_vars = defaultdict(set)
        for r in records:
            gp = r.get("group_point")
            if gp is None:  # records carry the group point via point minus agent grid keys
                gp = {}
            self.group_vars[r["group"]].update(gp)
        agent_grid_keys = {a["name"]: set(a.get("grid", {})) for a in exp.get("agents", [])}
        for r in records:
            if r.get("group_point") is None:
                keys = agent_grid_keys.get(r["agent"], set())
                self.group_vars[r["group"]].update(k for k in r.get("point", {}) if k not in keys)
        for r in records:
            if r["group"] not in self.group_order:
                self.group_order.append(r["group"])
            if r["agent"] not in self.agent_order:
                self.agent_order.append(r["agent"])
        self.records = records

    def groups(self) -> list[str]:
        present = {r["group"] for r in self.records}
        return [g for g in self.group_order if g in present]

    def series(self, group: str | None = None) -> "OrderedDict[tuple, list[dict]]":
        """``(group, agent, apoint-json) -> records``, in file order of agents."""
        out: dict[tuple, list[dict]] = {}
        for r in self.records:
            if group is not None and r["group"] != group:
                continue
            ap = _agent_point(r, self.group_vars[r["group"]])
            out.setdefault((r["group"], r["agent"], json.dumps(ap, sort_keys=False)), []).append(r)
        order = {a: i for i, a in enumerate(self.agent_order)}
        gorder = {g: i for i, g in enumerate(self.group_order)}
        return OrderedDict(sorted(out.items(), key=lambda kv: (gorder.get(kv[0][0], 1e9),
                                                               order.get(kv[0][1], 1e9))))


def aggregate(records: list[dict], metric: str = "return") -> dict:
    return _stats([r.get(metric) for r in records])


# --- report kinds ---------------------------------------------------------------------------
def _table(idx: Index, metric: str) -> tuple[list[str], dict]:
    groups = idx.groups()
    paper = {g["name"]: g.get("paper", {}) for g in idx.exp.get("groups", [])}
    cols: list[tuple[str, str]] = []  # (agent, apoint-json)
    for (g, a, ap) in idx.series():
        if (a, ap) not in cols:
            cols.append((a, ap))
    any_paper = any(paper.get(g) for g in groups)
    head = ["task"]
    for a, ap in cols:
        label = _series_label(a, json.loads(ap))
        head.append(f"{label} (ours)" if any_paper else label)
        if any_paper:
            head.append(f"{label} (paper)")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    data = {"rows": groups, "columns": [_series_label(a, json.loads(ap)) for a, ap in cols], "cells": {}}
    for g in groups:
        ser = idx.series(g)
        cells = {}
        for a, ap in cols:
            recs = ser.get((g, a, ap), [])
            cells[(a, ap)] = _stats([r.get(metric) for r in recs])
        best = max((s["mean"] for s in cells.values() if s["n"]), default=None)
        row = [g]
        for a, ap in cols:
            s = cells[(a, ap)]
            text = fmt_mean_sd(s["mean"], s["sd"]) if s["n"] else "-"
            if s["n"] and len(cols) > 1 and s["mean"] == best:
                text = f"**{text}**"
            if s["n"]:
                text += f" (n={s['n']})"
            row.append(text)
            if any_paper:
                row.append(str(paper.get(g, {}).get(a, "")))
            data["cells"][f"{g}|{_series_label(a, json.loads(ap))}"] = {**s, "paper": paper.get(g, {}).get(a)}
        lines.append("| " + " | ".join(row) + " |")
    return lines, data


def _curve(idx: Index, metric: str) -> tuple[list[str], dict]:
    x = idx.exp.get("x")
    refs = idx.exp.get("references", [])
    lines: list[str] = []
    data = {"x": idx.exp.get("x_label") or x, "panels": {}}
    for g in idx.groups():
        ser = idx.series(g)
        curves = OrderedDict()
        xs_all = set()
        for (gg, a, ap), recs in ser.items():
            by_x = defaultdict(list)
            for r in recs:
                by_x[r.get("point", {}).get(x)].append(r.get(metric))
            pts = sorted((k, _stats(v)) for k, v in by_x.items() if k is not None)
            curves[_series_label(a, json.loads(ap))] = pts
            xs_all.update(k for k, _ in pts)
        xs = sorted(xs_all)
        grefs = [r for r in refs if not r.get("groups") or g in r["groups"]]
        data["panels"][g] = {"curves": {k: [[px, s["mean"], s["sd"], s["n"]] for px, s in v]
                                        for k, v in curves.items()},
                             "references": grefs}
        lines.append(f"**{g}** ({metric}, mean[SD] over runs)")
        lines.append("")
        head = [str(x)] + list(curves) + [r["label"] for r in grefs]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for px in xs:
            row = [str(px)]
            for pts in curves.values():
                s = dict(pts).get(px)
                row.append(fmt_mean_sd(s["mean"], s["sd"]) if s else "-")
            for r in grefs:
                row.append(f"{r['slope'] * float(px) + r['intercept']:.1f}")
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    return lines, data


def _query_prob(idx: Index) -> tuple[list[str], dict]:
    lines, data = [], {"panels": {}}
    panels: dict[str, OrderedDict] = OrderedDict()
    for g in idx.groups():
        for (gg, a, ap), recs in idx.series(g).items():
            by_gp = OrderedDict()  # one panel per group grid point (e.g. T = 30 and T = 50)
            for r in recs:
                if r.get("queried") is not None:
                    by_gp.setdefault(_point_label(r.get("group_point") or {}), []).append(r["queried"])
            for gp, arrays in by_gp.items():
                T = max(len(q) for q in arrays)
                m = np.full((len(arrays), T), np.nan)
                for i, q in enumerate(arrays):
                    m[i, :len(q)] = q
                panel = f"{g} {gp}".strip()
                panels.setdefault(panel, OrderedDict())[_series_label(a, json.loads(ap))] = (
                    np.nanmean(m, axis=0), len(arrays))
    for g, curves in panels.items():
        data["panels"][g] = {k: {"p": [float(v) for v in p], "n": n} for k, (p, n) in curves.items()}
        T = max(len(p) for p, _ in curves.values())
        lines.append(f"**{g}**: probability of querying at each step (t from 1)")
        lines.append("")
        head = ["t"] + [f"{k} (n={n})" for k, (_, n) in curves.items()]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for t in range(T):
            row = [str(t + 1)] + [f"{p[t]:.2f}" if t < len(p) and math.isfinite(p[t]) else "-"
                                  for p, _ in curves.values()]
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    return lines, data


def _best_q(root_q, root_visits, i: int) -> float:
    if root_q is None:
        return float("nan")
    q = np.asarray([[np.nan if v is None else v for v in row] for row in root_q], dtype=float)
    if q.shape[0] <= i:
        return float("nan")
    row = q[i]
    if root_visits is not None:
        vis = np.asarray([[0 if v is None else v for v in r] for r in root_visits], dtype=float)[i]
        row = np.where(vis > 0, row, np.nan)
    return float(np.nanmax(row)) if np.any(np.isfinite(row)) else float("nan")


def _q_vs_sims(idx: Index) -> tuple[list[str], dict]:
    lines, data = [], {"panels": {}}
    for g in idx.groups():
        panel = OrderedDict()
        for (gg, a, ap), recs in idx.series(g).items():
            by_sims = defaultdict(lambda: ([], []))
            for r in recs:
                for e in r.get("trace", []):
                    qn = _best_q(e.get("root_q"), e.get("root_visits"), 0)
                    qq = _best_q(e.get("root_q"), e.get("root_visits"), 1)
                    by_sims[int(e["sims"])][0].append(qn)
                    by_sims[int(e["sims"])][1].append(qq)
            rows = []
            for sims in sorted(by_sims):
                qn, qq = by_sims[sims]
                rows.append([sims, float(np.nanmean(qn)) if np.any(np.isfinite(qn)) else float("nan"),
                             float(np.nanmean(qq)) if np.any(np.isfinite(qq)) else float("nan"), len(qn)])
            panel[_series_label(a, json.loads(ap))] = rows
        data["panels"][g] = panel
        for label, rows in panel.items():
            lines.append(f"**{g}, {label}**: root Q at the first step (best action of each kind), mean over runs")
            lines.append("")
            lines.append("| simulations | Q(no query) | Q(query) | runs |")
            lines.append("|---|---|---|---|")
            for sims, qn, qq, n in rows:
                lines.append(f"| {sims} | {qn:.3f} | {qq:.3f} | {n} |")
            lines.append("")
    return lines, data


def _scatter(idx: Index) -> tuple[list[str], dict]:
    lines, data = [], {"panels": {}}
    for g in idx.groups():
        pts = []
        for (gg, a, ap), recs in idx.series(g).items():
            ret = _stats([r.get("return") for r in recs])
            q = _stats([r.get("queries") for r in recs])
            pts.append({"agent": a, "point": json.loads(ap), "queries": q["mean"], "queries_sd": q["sd"],
                        "return": ret["mean"], "return_sd": ret["sd"], "n": ret["n"]})
        data["panels"][g] = pts
        lines.append(f"**{g}**: mean queries and mean return per setting")
        lines.append("")
        lines.append("| agent | setting | queries | return | runs |")
        lines.append("|---|---|---|---|---|")
        for p in pts:
            lines.append(f"| {p['agent']} | {_point_label(p['point']) or '-'} | "
                         f"{fmt_mean_sd(p['queries'], p['queries_sd'])} | {fmt_mean_sd(p['return'], p['return_sd'])} "
                         f"| {p['n']} |")
        lines.append("")
    return lines, data


def tune_choice(idx: Index, metric: str = "return") -> tuple[dict, list[str]]:
    """The tuned-hyperparameter mapping and its Markdown."""
    glob = idx.exp.get("tune_global")
    lines = []
    params, per_group, scores = {}, {}, {}
    for g in idx.groups():
        by_agent = defaultdict(list)
        for (gg, a, ap), recs in idx.series(g).items():
            point = json.loads(ap)
            if not point:
                continue
            by_agent[a].append((point, _stats([r.get(metric) for r in recs])))
        for a, cands in by_agent.items():
            best_point, best = max(cands, key=lambda ps: (ps[1]["mean"] if ps[1]["n"] else -math.inf))
            chosen = {f"{a}.{k}": v for k, v in best_point.items()}
            if g == glob:
                params.update(chosen)
            else:
                per_group.setdefault(g, {}).update(chosen)
            scores[f"{g}|{a}"] = [{"point": p, **s} for p, s in cands]
            lines.append(f"**{g}, {a}** ({metric}; best marked)")
            lines.append("")
            lines.append("| setting | mean[SD] | runs |")
            lines.append("|---|---|---|")
            for p, s in cands:
                mark = " **(best)**" if p == best_point else ""
                lines.append(f"| {_point_label(p)} | {fmt_mean_sd(s['mean'], s['sd'])}{mark} | {s['n']} |")
            lines.append("")
    return {"params": params, "per_group": per_group, "scores": scores, "global_group": glob}, lines


# --- figures --------------------------------------------------------------------------------
def _figure(n_panels: int, width=5.0, height=3.6):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    cols = min(n_panels, 3)
    rows = -(-n_panels // cols)
    fig = Figure(figsize=(width * cols, height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(rows, cols, i + 1) for i in range(n_panels)]
    return fig, axes


def _legend(ax, size):
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=size)


def _png_table(data, title, path, metric):
    rows, cols = data["rows"], data["columns"]
    fig, (ax,) = _figure(1, width=max(6.0, 1.1 * len(rows) + 2), height=4.0)
    w = 0.8 / max(len(cols), 1)
    for j, c in enumerate(cols):
        means = [data["cells"].get(f"{r}|{c}", {}).get("mean", np.nan) for r in rows]
        sds = [data["cells"].get(f"{r}|{c}", {}).get("sd", np.nan) for r in rows]
        xs = np.arange(len(rows)) + (j - (len(cols) - 1) / 2) * w
        ax.bar(xs, means, w, yerr=np.nan_to_num(np.asarray(sds, dtype=float)), label=f"{c} (ours)", capsize=2,
               alpha=0.85)
        paper = [parse_paper_value(data["cells"].get(f"{r}|{c}", {}).get("paper")) for r in rows]
        px = [x for x, p in zip(xs, paper) if p]
        if px:
            ax.scatter(px, [p[0] for p in paper if p], marker="_", s=250, color="black", zorder=3,
                       label="paper" if j == 0 else None)
    ax.set_xticks(np.arange(len(rows)), rows, rotation=30, ha="right")
    ax.set_ylabel(metric)
    ax.set_title(title)
    _legend(ax, 8)
    fig.savefig(path, dpi=110)


def _png_curve(data, title, path, metric):
    panels = data["panels"]
    fig, axes = _figure(len(panels))
    for ax, (g, p) in zip(axes, panels.items()):
        xs_all = []
        for label, pts in p["curves"].items():
            if not pts:
                continue
            xs = [float(q[0]) for q in pts]
            xs_all += xs
            m = np.array([q[1] for q in pts])
            se = np.array([q[2] / math.sqrt(q[3]) if q[3] > 1 and math.isfinite(q[2]) else 0.0 for q in pts])
            ax.plot(xs, m, marker="o", ms=3, label=label)
            ax.fill_between(xs, m - se, m + se, alpha=0.2)
        if xs_all:
            grid = np.linspace(min(xs_all), max(xs_all), 50)
            for r, ls in zip(p["references"], ["--", ":", "-.", (0, (5, 5))] * 10):
                ax.plot(grid, r["slope"] * grid + r["intercept"], color="grey", ls=ls, lw=1, label=r["label"])
        ax.set_xlabel(data["x"])
        ax.set_ylabel(f"mean {metric}")
        ax.set_title(g if len(panels) > 1 else title)
        _legend(ax, 7)
    if len(panels) > 1:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)


def _png_query_prob(data, title, path):
    panels = data["panels"]
    fig, axes = _figure(len(panels))
    for ax, (g, p) in zip(axes, panels.items()):
        for label, d in p.items():
            ax.plot(np.arange(1, len(d["p"]) + 1), d["p"], marker=".", label=label)
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel("timestep")
        ax.set_ylabel("P(query)")
        ax.set_title(g)
        _legend(ax, 7)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)


def _png_q_vs_sims(data, title, path):
    items = [(g, label, rows) for g, panel in data["panels"].items() for label, rows in panel.items()]
    fig, axes = _figure(len(items))
    for ax, (g, label, rows) in zip(axes, items):
        if rows:
            s = [r[0] for r in rows]
            ax.plot(s, [r[1] for r in rows], label="Q(no query)")
            ax.plot(s, [r[2] for r in rows], label="Q(query)")
            if min(s) > 0 and max(s) / min(s) > 20:
                ax.set_xscale("log")
        ax.set_xlabel("simulations")
        ax.set_ylabel("root Q, first step")
        ax.set_title(f"{g}: {label}")
        _legend(ax, 8)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)


def _png_scatter(data, title, path):
    panels = data["panels"]
    fig, axes = _figure(len(panels))
    for ax, (g, pts) in zip(axes, panels.items()):
        for agent in dict.fromkeys(p["agent"] for p in pts):
            sel = [p for p in pts if p["agent"] == agent]
            ax.errorbar([p["queries"] for p in sel], [p["return"] for p in sel],
                        yerr=[p["return_sd"] / math.sqrt(p["n"]) if p["n"] > 1 and math.isfinite(p["return_sd"])
                              else 0 for p in sel],
                        fmt="o", ms=4, capsize=2, label=agent)
        ax.set_xlabel("mean number of queries")
        ax.set_ylabel("mean return")
        ax.set_title(g)
        _legend(ax, 8)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)


# --- rerun ----------------------------------------------------------------------------------
def _rerun(path: Path, name: str, outputs: dict):
    import rerun as rr

    rec = rr.RecordingStream(f"arlkit-report-{name}")
    rec.save(str(path))
    for kind, data in outputs.items():
        if kind == "table":
            for j, col in enumerate(data["columns"]):
                for i, row in enumerate(data["rows"]):
                    cell = data["cells"].get(f"{row}|{col}")
                    if not cell or not cell["n"]:
                        continue
                    rec.set_time("index", sequence=i)
                    rec.log([name, "table", col, "ours"], rr.Scalars([cell["mean"]]))
                    pv = parse_paper_value(cell.get("paper")) if cell.get("paper") is not None else None
                    if pv:
                        rec.log([name, "table", col, "paper"], rr.Scalars([pv[0]]))
        elif kind == "curve":
            for g, p in data["panels"].items():
                for label, pts in p["curves"].items():
                    for i, q in enumerate(pts):
                        x = q[0]
                        rec.set_time("index", sequence=int(x) if float(x).is_integer() else i)
                        rec.log([name, "curve", g, label], rr.Scalars([q[1]]))
                for r in p["references"]:
                    for pts in p["curves"].values():
                        for q in pts:
                            x = q[0]
                            if float(x).is_integer():
                                rec.set_time("index", sequence=int(x))
                                rec.log([name, "curve", g, r["label"]],
                                        rr.Scalars([r["slope"] * float(x) + r["intercept"]]))
                        break
        elif kind == "query-prob":
            for g, p in data["panels"].items():
                for label, d in p.items():
                    for t, v in enumerate(d["p"]):
                        rec.set_time("index", sequence=t + 1)
                        rec.log([name, "query-prob", g, label], rr.Scalars([v]))
        elif kind == "q-vs-sims":
            for g, panel in data["panels"].items():
                for label, rows in panel.items():
                    for sims, qn, qq, _ in rows:
                        rec.set_time("index", sequence=int(sims))
                        rec.log([name, "q-vs-sims", g, label, "Q(no query)"], rr.Scalars([qn]))
                        rec.log([name, "q-vs-sims", g, label, "Q(query)"], rr.Scalars([qq]))
        elif kind == "scatter":
            rec.set_time("index", sequence=0)
            for g, pts in data["panels"].items():
                for agent in dict.fromkeys(p["agent"] for p in pts):
                    sel = [p for p in pts if p["agent"] == agent]
                    rec.log([name, "scatter", g, agent],
                            rr.Points2D([[p["queries"], p["return"]] for p in sel],
                                        labels=[_point_label(p["point"]) or agent for p in sel]))
    rec.flush()
    rec.disconnect()


# --- the entry point ------------------------------------------------------------------------
def write_report(results: str | Path, *, out: str | Path | None = None, plots: bool = True,
                 rerun: bool = True) -> dict[str, Any]:
    """Render every report kind of the experiment behind ``results``. Returns the paths
    written (``markdown``, ``pngs``, ``rerun``, ``tuned``) and any ``notes``."""
    meta, records, rdir = load_results(results)
    exp = meta.get("experiment", {})
    name = exp.get("name", rdir.name)
    out_dir = Path(out) if out is not None else rdir
    out_dir.mkdir(parents=True, exist_ok=True)
    metric = exp.get("metric", "return")
    idx = Index(meta, records)
    written: dict[str, Any] = {"pngs": [], "notes": []}
    md = [f"# {exp.get('title', name)}", ""]
    if exp.get("paper"):
        md.append(f"Reproduces: {exp['paper']}.")
    if exp.get("description"):
        md += ["", exp["description"]]
    md += [""]
    budget = meta.get("budget")
    facts = [f"experiment `{name}`", f"{len(records)} runs"]
    if budget:
        facts.append(f"budget `{budget}`")
    wall = sum(float(r.get("wall_s") or 0.0) for r in records)
    facts.append(f"total run time {wall:.1f} s (summed over runs)")
    md.append("- " + ", ".join(facts))
    if meta.get("vars"):
        md.append("- variables: " + ", ".join(f"`{k}={json.dumps(v)}`" for k, v in meta["vars"].items()))
    if meta.get("tuned_source"):
        md.append(f"- tuned hyperparameters: {meta['tuned_source']}")
    if meta.get("command"):
        md.append(f"- command: `{meta['command']}`")
    if meta.get("machine"):
        md.append(f"- machine: {meta['machine']}")
    md.append("")
    if not records:
        md.append("No finished runs yet.")
    outputs: dict[str, Any] = {}
    reports = exp.get("reports", ["table"])
    for kind in reports if records else ():
        if kind == "table":
            lines, data = _table(idx, metric)
            md += [f"## Table: {metric}, mean[SD] over runs", ""] + lines + [""]
        elif kind == "curve":
            lines, data = _curve(idx, metric)
            md += [f"## {metric} against {exp.get('x')}", ""] + lines
        elif kind == "query-prob":
            lines, data = _query_prob(idx)
            if not data["panels"]:
                written["notes"].append("query-prob: the records have no per-step 'queried' arrays "
                                        "(add record = [\"queried\"] to the experiment)")
            md += ["## Probability of querying per step", ""] + lines
        elif kind == "q-vs-sims":
            lines, data = _q_vs_sims(idx)
            md += ["## Root Q-values at the first step against simulations", ""] + lines
        elif kind == "scatter":
            lines, data = _scatter(idx)
            md += ["## Queries against return across settings", ""] + lines
        elif kind == "tune":
            tuned, lines = tune_choice(idx, metric)
            tuned.update({"experiment": name, "budget": budget})
            tpath = out_dir / "tuned.json"
            tpath.write_text(json.dumps(tuned, indent=2) + "\n", encoding="utf-8")
            written["tuned"] = str(tpath)
            md += ["## Hyperparameter search", "",
                   "Chosen (written to `tuned.json`): "
                   + (", ".join(f"`{k}={v}`" for k, v in tuned["params"].items()) or "(none)"), ""]
            for g, ps in tuned["per_group"].items():
                md.append(f"- {g}: " + ", ".join(f"`{k}={v}`" for k, v in ps.items()))
            md += [""] + lines
            data = {"tuned": tuned}
        else:
            continue
        outputs[kind] = data
    md_path = out_dir / "report.md"
    md_path.write_text("\n".join(md).rstrip() + "\n", encoding="utf-8")
    written["markdown"] = str(md_path)
    (out_dir / "report.json").write_text(json.dumps(outputs, indent=1, default=float) + "\n", encoding="utf-8")
    if plots and outputs:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            written["notes"].append("no PNG figures: matplotlib is not installed (pip install 'arlkit[plots]')")
        else:
            title = exp.get("title", name)
            for kind, data in outputs.items():
                p = out_dir / f"{name}-{kind}.png"
                if kind == "table":
                    _png_table(data, title, p, metric)
                elif kind == "curve":
                    _png_curve(data, title, p, metric)
                elif kind == "query-prob" and data["panels"]:
                    _png_query_prob(data, title, p)
                elif kind == "q-vs-sims":
                    _png_q_vs_sims(data, title, p)
                elif kind == "scatter":
                    _png_scatter(data, title, p)
                else:
                    continue
                written["pngs"].append(str(p))
    if rerun and outputs:
        rpath = out_dir / f"{name}.rrd"
        _rerun(rpath, name, outputs)
        written["rerun"] = str(rpath)
    return written
