"""``q-vs-sims``: the root's best Q(query) and Q(no query) at the first step against the
number of simulations, mean over runs (Fig. 5). Needs ``mode = "first-decision"`` records."""

from __future__ import annotations

import json
from collections import OrderedDict, defaultdict

import numpy as np

from arlkit.experiments.reports.common import Index, ReportSpec, Section, figure as new_figure, legend, series_label

__all__ = ["KIND", "section", "figure", "best_q"]

KIND = "q-vs-sims"


def best_q(root_q, root_visits, i: int) -> float:
    """The largest Q among the tried actions of kind ``i`` (0: no query, 1: query)."""
    if root_q is None:
        return float("nan")
    q = np.asarray([[np.nan if v is None else v for v in row] for row in root_q], dtype=float)
    if q.ndim != 2 or q.shape[0] <= i:
        return float("nan")
    row = q[i]
    if root_visits is not None:
        vis = np.asarray([[0 if v is None else v for v in r] for r in root_visits], dtype=float)
        if vis.shape == q.shape:
            row = np.where(vis[i] > 0, row, np.nan)
    return float(np.nanmax(row)) if np.any(np.isfinite(row)) else float("nan")


def _mean(values) -> float:
    a = np.asarray(values, dtype=float)
    if not np.any(np.isfinite(a)):
        return float("nan")
    with np.errstate(all="ignore"):
        return float(np.nanmean(a))


def section(idx: Index, spec: ReportSpec) -> Section:
    lines, data = [], {"panels": {}}
    for g in idx.groups():
        panel = OrderedDict()
        for (gg, a, ap), recs in idx.series(g).items():
            by_sims = defaultdict(lambda: ([], []))
            for r in recs:
                for e in r.get("trace") or []:
                    by_sims[int(e["sims"])][0].append(best_q(e.get("root_q"), e.get("root_visits"), 0))
                    by_sims[int(e["sims"])][1].append(best_q(e.get("root_q"), e.get("root_visits"), 1))
            rows = []
            for sims in sorted(by_sims):
                qn, qq = by_sims[sims]
                rows.append([sims, _mean(qn), _mean(qq), len(qn)])
            panel[series_label(a, json.loads(ap))] = rows
        data["panels"][g] = panel
        for label, rows in panel.items():
            lines.append(f"**{g}, {label}**: root Q at the first step (best action of each kind), mean over runs")
            lines.append("")
            lines.append("| simulations | Q(no query) | Q(query) | runs |")
            lines.append("|---|---|---|---|")
            for sims, qn, qq, n in rows:
                lines.append(f"| {sims} | {qn:.3f} | {qq:.3f} | {n} |")
            lines.append("")
    return Section(["## Root Q-values at the first step against simulations", ""] + lines, data)


def figure(data: dict, title: str, path, metric: str) -> bool:
    items = [(g, label, rows) for g, panel in data["panels"].items() for label, rows in panel.items()]
    if not items:
        return False
    fig, axes = new_figure(len(items))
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
        legend(ax, 8)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    return True
