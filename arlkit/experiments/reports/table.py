"""``table``: one row per group, one column per series (agent + hyperparameters), mean[SD]
of the metric with the paper's number beside ours and the best mean in bold (Table 1)."""

from __future__ import annotations

import json

import numpy as np

from arlkit.experiments.reports.common import (Index, ReportSpec, Section, figure as new_figure, fmt_mean_sd,
                                               legend, parse_paper_value, series_label, stats)

__all__ = ["KIND", "section", "figure"]

KIND = "table"


def section(idx: Index, spec: ReportSpec) -> Section:
    metric = spec.metric
    groups = idx.groups()
    cols: list[tuple[str, str]] = []  # (agent, apoint-json)
    for (g, a, ap) in idx.series():
        if (a, ap) not in cols:
            cols.append((a, ap))
    # the paper's column only beside an agent the paper reports (not, e.g., arlkit's own defaults)
    with_paper = {a for g in groups for a in idx.paper(g)}
    head = ["task"]
    for a, ap in cols:
        label = series_label(a, json.loads(ap))
        head.append(f"{label} (ours)" if a in with_paper else label)
        if a in with_paper:
            head.append(f"{label} (paper)")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    data = {"rows": groups, "columns": [series_label(a, json.loads(ap)) for a, ap in cols], "cells": {}}
    for g in groups:
        ser = idx.series(g)
        cells = {}
        for a, ap in cols:
            recs = ser.get((g, a, ap), [])
            cells[(a, ap)] = stats([r.get(metric) for r in recs])
        best = max((s["mean"] for s in cells.values() if s["n"]), default=None)
        row = [g]
        paper = idx.paper(g)
        for a, ap in cols:
            s = cells[(a, ap)]
            text = fmt_mean_sd(s["mean"], s["sd"]) if s["n"] else "-"
            if s["n"] and len(cols) > 1 and s["mean"] == best:
                text = f"**{text}**"
            if s["n"]:
                text += f" (n={s['n']})"
            row.append(text)
            if a in with_paper:
                row.append(str(paper.get(a, "")))
            data["cells"][f"{g}|{series_label(a, json.loads(ap))}"] = {**s, "paper": paper.get(a)}
        lines.append("| " + " | ".join(row) + " |")
    return Section([f"## Table: {metric}, mean[SD] over runs", ""] + lines + [""], data)


def figure(data: dict, title: str, path, metric: str) -> bool:
    rows, cols = data["rows"], data["columns"]
    fig, (ax,) = new_figure(1, width=max(6.0, 1.1 * len(rows) + 2), height=4.0)
    w = 0.8 / max(len(cols), 1)
    for j, c in enumerate(cols):
        means = [data["cells"].get(f"{r}|{c}", {}).get("mean", np.nan) for r in rows]
        sds = [data["cells"].get(f"{r}|{c}", {}).get("sd", np.nan) for r in rows]
        xs = np.arange(len(rows)) + (j - (len(cols) - 1) / 2) * w
        paper = [parse_paper_value(data["cells"].get(f"{r}|{c}", {}).get("paper")) for r in rows]
        ax.bar(xs, means, w, yerr=np.nan_to_num(np.asarray(sds, dtype=float)),
               label=f"{c} (ours)" if any(paper) else c, capsize=2, alpha=0.85)
        px = [x for x, p in zip(xs, paper) if p]
        if px:
            ax.scatter(px, [p[0] for p in paper if p], marker="_", s=250, color="black", zorder=3,
                       label="paper" if j == 0 else None)
    ax.set_xticks(np.arange(len(rows)), rows, rotation=30, ha="right")
    ax.set_ylabel(metric)
    ax.set_title(title)
    legend(ax, 8)
    fig.savefig(path, dpi=110)
    return True
