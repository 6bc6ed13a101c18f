"""``scatter``: mean queries against mean return, one point per series (agent and
hyperparameter setting) per group (Fig. 10)."""

from __future__ import annotations

import json
import math

from arlkit.experiments.reports.common import (Index, ReportSpec, Section, figure as new_figure, fmt_mean_sd,
                                               legend, point_label, stats)

__all__ = ["KIND", "section", "figure"]

KIND = "scatter"


def section(idx: Index, spec: ReportSpec) -> Section:
    lines, data = [], {"panels": {}}
    for g in idx.groups():
        pts = []
        for (gg, a, ap), recs in idx.series(g).items():
            ret = stats([r.get("return") for r in recs])
            q = stats([r.get("queries") for r in recs])
            pts.append({"agent": a, "point": json.loads(ap), "queries": q["mean"], "queries_sd": q["sd"],
                        "return": ret["mean"], "return_sd": ret["sd"], "n": ret["n"]})
        data["panels"][g] = pts
        lines.append(f"**{g}**: mean queries and mean return per setting")
        lines.append("")
        lines.append("| agent | setting | queries | return | runs |")
        lines.append("|---|---|---|---|---|")
        for p in pts:
            lines.append(f"| {p['agent']} | {point_label(p['point']) or '-'} | "
                         f"{fmt_mean_sd(p['queries'], p['queries_sd'])} | {fmt_mean_sd(p['return'], p['return_sd'])} "
                         f"| {p['n']} |")
        lines.append("")
    return Section(["## Queries against return across settings", ""] + lines, data)


def figure(data: dict, title: str, path, metric: str) -> bool:
    panels = data["panels"]
    fig, axes = new_figure(len(panels))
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
        legend(ax, 8)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    return True
