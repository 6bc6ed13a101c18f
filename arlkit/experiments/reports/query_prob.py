"""``query-prob``: the probability of querying at each real step, one panel per group and
group grid point (Figs. 4, 9). Needs records with ``record = ["queried"]``."""

from __future__ import annotations

import json
import math
from collections import OrderedDict

import numpy as np

from arlkit.experiments.reports.common import (Index, ReportSpec, Section, figure as new_figure, legend,
                                               point_label, series_label)

__all__ = ["KIND", "section", "figure"]

KIND = "query-prob"


def section(idx: Index, spec: ReportSpec) -> Section:
    lines, data = [], {"panels": {}}
    panels: dict[str, OrderedDict] = OrderedDict()
    for g in idx.groups():
        for (gg, a, ap), recs in idx.series(g).items():
            by_gp = OrderedDict()  # one panel per group grid point (e.g. T = 30 and T = 50)
            for r in recs:
                if r.get("queried"):
                    by_gp.setdefault(point_label(r.get("group_point") or {}), []).append(r["queried"])
            for gp, arrays in by_gp.items():
                T = max(len(q) for q in arrays)
                m = np.full((len(arrays), T), np.nan)
                for i, q in enumerate(arrays):
                    m[i, :len(q)] = q
                panel = f"{g} {gp}".strip()
                with np.errstate(all="ignore"):
                    p = np.nanmean(m, axis=0)
                panels.setdefault(panel, OrderedDict())[series_label(a, json.loads(ap))] = (p, len(arrays))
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
    notes = () if data["panels"] else ("query-prob: the records have no per-step 'queried' arrays "
                                       "(add record = [\"queried\"] to the experiment)",)
    return Section(["## Probability of querying per step", ""] + lines, data, notes)


def figure(data: dict, title: str, path, metric: str) -> bool:
    panels = data["panels"]
    if not panels:
        return False
    fig, axes = new_figure(len(panels))
    for ax, (g, p) in zip(axes, panels.items()):
        for label, d in p.items():
            ax.plot(np.arange(1, len(d["p"]) + 1), d["p"], marker=".", label=label)
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel("timestep")
        ax.set_ylabel("P(query)")
        ax.set_title(g)
        legend(ax, 7)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    return True
