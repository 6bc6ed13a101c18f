"""Report kinds as data: one module per kind, each with a ``section(idx, spec)`` that
returns its Markdown and numbers (:class:`~arlkit.experiments.reports.common.Section`) and a
``figure(data, title, path, metric)`` that draws its PNG (or None). The Rerun recording of
each kind lives in the viewer plugin (``arlkit_viewer.report_recording``), registered as a
``report-recorder`` component, so the core needs no viewer.

=========== =====================================================================
kind        what
=========== =====================================================================
table       mean[SD] per group and series, the paper's value beside ours (Table 1)
curve       the metric against a grid variable, with reference lines (Figs. 3, 7, 8)
query-prob  the probability of querying per step (Figs. 4, 9)
q-vs-sims   root Q(query) and Q(no query) against simulations (Fig. 5)
scatter     mean queries against mean return per setting (Fig. 10)
query-pairs mean queries and visits per state-action pair (the variance experiment)
tune        the grid search; writes tuned.json
=========== =====================================================================
"""

from __future__ import annotations

from arlkit.experiments.reports import curve, q_vs_sims, query_pairs, query_prob, scatter, table, tune

__all__ = ["KINDS"]

#: Report kind name -> its module (in the order ``report = [...]`` may list them).
KINDS = {m.KIND: m for m in (table, curve, query_prob, q_vs_sims, scatter, query_pairs, tune)}
