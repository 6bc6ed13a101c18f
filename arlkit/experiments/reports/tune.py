"""``tune``: the grid search. The best setting of each agent with a grid on the ``[tune]
global`` group becomes ``params``, each other group's best becomes ``per_group``; both go to
``tuned.json`` beside the report (Table 1 and the bandit figures read it)."""

from __future__ import annotations

import json
import math
from collections import defaultdict

from arlkit.experiments.reports.common import Index, ReportSpec, Section, fmt_mean_sd, point_label, stats

__all__ = ["KIND", "section", "figure", "tune_choice"]

KIND = "tune"


def tune_choice(idx: Index, spec: ReportSpec) -> tuple[dict, list[str]]:
    """The tuned-hyperparameter mapping and its Markdown."""
    metric, glob = spec.metric, spec.tune_global
    lines = []
    params, per_group, scores = {}, {}, {}
    for g in idx.groups():
        by_agent = defaultdict(list)
        for (gg, a, ap), recs in idx.series(g).items():
            point = json.loads(ap)
            if not point:
                continue
            by_agent[a].append((point, stats([r.get(metric) for r in recs])))
        for a, cands in by_agent.items():
            best_point, best = max(cands, key=lambda ps: (ps[1]["mean"] if ps[1]["n"] and math.isfinite(
                ps[1]["mean"]) else -math.inf))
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
                lines.append(f"| {point_label(p)} | {fmt_mean_sd(s['mean'], s['sd'])}{mark} | {s['n']} |")
            lines.append("")
    return {"params": params, "per_group": per_group, "scores": scores, "global_group": glob}, lines


def section(idx: Index, spec: ReportSpec, *, budget: str | None = None) -> Section:
    tuned, lines = tune_choice(idx, spec)
    tuned.update({"experiment": spec.name, "budget": budget})
    md = ["## Hyperparameter search", "",
          "Chosen (written to `tuned.json`): "
          + (", ".join(f"`{k}={v}`" for k, v in tuned["params"].items()) or "(none)"), ""]
    for g, ps in tuned["per_group"].items():
        md.append(f"- {g}: " + ", ".join(f"`{k}={v}`" for k, v in ps.items()))
    md += [""] + lines
    return Section(md, {"tuned": tuned}, files={"tuned.json": tuned})


figure = None  # no figure of its own (the tune experiments add a scatter report)
