"""``curve``: the metric against the grid variable ``x``, one line per group and series,
plus the experiment's straight reference lines (Figs. 3, 7, 8)."""

from __future__ import annotations

import json
import math
from collections import OrderedDict, defaultdict

import numpy as np

from arlkit.experiments.reports.common import (Index, ReportSpec, Section, figure as new_figure, fmt_mean_sd,
                                               legend, series_label, sort_key, stats)

__all__ = ["KIND", "section", "figure"]

KIND = "curve"


def _number(x) -> float | None:
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else None


def section(idx: Index, spec: ReportSpec) -> Section:
    metric, x = spec.metric, spec.x
    lines: list[str] = []
    data = {"x": spec.x_label or x, "panels": {}}
    for g in idx.groups():
        ser = idx.series(g)
        curves = OrderedDict()
        xs_all = set()
        for (gg, a, ap), recs in ser.items():
            by_x = defaultdict(list)
            for r in recs:
                by_x[r.get("point", {}).get(x)].append(r.get(metric))
            pts = sorted(((k, stats(v)) for k, v in by_x.items() if k is not None), key=lambda p: sort_key(p[0]))
            curves[series_label(a, json.loads(ap))] = pts
            xs_all.update(k for k, _ in pts)
        xs = sorted(xs_all, key=sort_key)
        grefs = [r for r in spec.references if not r.get("groups") or g in r["groups"]]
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
                row.append(f"{r['slope'] * _number(px) + r['intercept']:.1f}" if _number(px) is not None else "-")
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    return Section([f"## {metric} against {x}", ""] + lines, data)


def figure(data: dict, title: str, path, metric: str) -> bool:
    panels = data["panels"]
    fig, axes = new_figure(len(panels))
    for ax, (g, p) in zip(axes, panels.items()):
        xs_all = []
        for label, pts in p["curves"].items():
            pts = [q for q in pts if _number(q[0]) is not None]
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
        legend(ax, 7)
    if len(panels) > 1:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
    return True
