"""``query-pairs``: where each agent spends its queries: the mean number of queries and of
visits per run at every state-action pair, one table per group (the ``variance``
experiment). Needs records with ``record = ["queried", "states", "actions"]``."""

from __future__ import annotations

import json

import numpy as np

from arlkit.experiments.reports.common import (Index, ReportSpec, Section, figure as new_figure, fmt_mean_sd,
                                               legend, series_label, stats)

__all__ = ["KIND", "section", "figure", "pair_counts"]

KIND = "query-pairs"


def pair_counts(rec: dict) -> tuple[dict, dict] | None:
    """``({(s, a): queries}, {(s, a): visits})`` of one run's record, or None without the
    per-step arrays."""
    q, st, ac = rec.get("queried"), rec.get("states"), rec.get("actions")
    if not q or st is None or ac is None or not (len(q) == len(st) == len(ac)):
        return None
    queries: dict = {}
    visits: dict = {}
    for qi, s, a in zip(q, st, ac):
        key = (int(s), int(a))
        visits[key] = visits.get(key, 0) + 1
        if qi:
            queries[key] = queries.get(key, 0) + 1
    return queries, visits


def section(idx: Index, spec: ReportSpec) -> Section:
    lines, data, notes = [], {"panels": {}}, []
    for g in idx.groups():
        rows = []
        pairs: set = set()
        for (gg, a, ap), recs in idx.series(g).items():
            counted = [c for c in (pair_counts(r) for r in recs) if c is not None]
            if not counted:
                continue
            for qs, vs in counted:
                pairs.update(vs)
            rows.append((series_label(a, json.loads(ap)), counted, stats([r.get("return") for r in recs])))
        if not rows:
            notes.append(f"query-pairs: group {g!r} has no per-step records (record = [\"queried\", \"states\", "
                         f"\"actions\"])")
            continue
        order = sorted(pairs)
        panel = {"pairs": [list(p) for p in order], "series": {}}
        lines.append(f"**{g}**: mean queries per run at each (state, action), visits in brackets")
        lines.append("")
        head = ["agent", "return"] + [f"({s}, {a})" for s, a in order] + ["queries"]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for label, counted, ret in rows:
            n = len(counted)
            q_mean = [sum(qs.get(p, 0) for qs, _ in counted) / n for p in order]
            v_mean = [sum(vs.get(p, 0) for _, vs in counted) / n for p in order]
            panel["series"][label] = {"queries": q_mean, "visits": v_mean, "runs": n, "return": ret["mean"],
                                      "return_sd": ret["sd"]}
            cells = [f"{q:.2f} [{v:.1f}]" for q, v in zip(q_mean, v_mean)]
            lines.append("| " + " | ".join([label, fmt_mean_sd(ret["mean"], ret["sd"])] + cells
                                           + [f"{sum(q_mean):.2f}"]) + " |")
        lines.append("")
        data["panels"][g] = panel
    return Section(["## Where the queries go", ""] + lines, data, tuple(notes))


def figure(data: dict, title: str, path, metric: str) -> bool:
    panels = data["panels"]
    if not panels:
        return False
    from matplotlib import colormaps

    fig, axes = new_figure(len(panels), width=6.0)
    for ax, (g, panel) in zip(axes, panels.items()):
        pairs = [tuple(p) for p in panel["pairs"]]
        # A series that never queried (an oracle, a random policy) has no bars to show.
        series = {k: v for k, v in panel["series"].items() if any(q > 0 for q in v["queries"])}
        colours = colormaps["tab20" if len(series) > 10 else "tab10"]
        w = 0.8 / max(len(series), 1)
        for j, (label, s) in enumerate(series.items()):
            xs = np.arange(len(pairs)) + (j - (len(series) - 1) / 2) * w
            ax.bar(xs, s["queries"], w, label=label, color=colours(j))
        ax.set_xticks(np.arange(len(pairs)), [f"({s}, {a})" for s, a in pairs])
        ax.set_xlabel("(state, action)")
        ax.set_ylabel("mean queries per run")
        ax.set_title(g)
        legend(ax, 7)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    return True
