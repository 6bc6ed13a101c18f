"""An experiment report's numbers as a Rerun recording (``NAME.rrd`` beside ``report.md``).

This is the recording part of each report kind of :mod:`arlkit.experiments.reports`
(the core writes the Markdown and the figures; this plugin module writes the recording,
so the core works without the viewer). :class:`ReportRecorder` is what the ``rerun``
report-recorder component builds; ``KIND_LOGGERS`` holds one function per kind, each
reading the kind's data as written to ``report.json``.

Entities (``{name}`` is the experiment's name), all on the ``index`` timeline:

* ``{name}/table/{column}/ours`` and ``.../paper``: one scalar per row (row index).
* ``{name}/curve/{group}/{series}`` and ``.../{reference label}``: the curve at each x.
* ``{name}/query-prob/{panel}/{series}``: P(query) at each step t (from 1).
* ``{name}/q-vs-sims/{group}/{series}/Q(no query)`` and ``.../Q(query)``: at each simulation count.
* ``{name}/scatter/{group}/{agent}``: ``Points2D`` of (mean queries, mean return), labelled by setting.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["ReportRecorder", "KIND_LOGGERS"]


def _paper_value(text):
    from arlkit.experiments.reports.common import parse_paper_value

    return parse_paper_value(text)


def _point_label(point: dict) -> str:
    return " ".join(f"{k}={v}" for k, v in point.items())


def _table(rr, rec, name, data):
    for j, col in enumerate(data["columns"]):
        for i, row in enumerate(data["rows"]):
            cell = data["cells"].get(f"{row}|{col}")
            if not cell or not cell["n"]:
                continue
            rec.set_time("index", sequence=i)
            rec.log([name, "table", col, "ours"], rr.Scalars([cell["mean"]]))
            pv = _paper_value(cell.get("paper")) if cell.get("paper") is not None else None
            if pv:
                rec.log([name, "table", col, "paper"], rr.Scalars([pv[0]]))


def _integral(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and float(x).is_integer()


def _curve(rr, rec, name, data):
    for g, p in data["panels"].items():
        for label, pts in p["curves"].items():
            for i, q in enumerate(pts):
                x = q[0]
                rec.set_time("index", sequence=int(x) if _integral(x) else i)
                rec.log([name, "curve", g, label], rr.Scalars([q[1]]))
        for r in p["references"]:
            for pts in p["curves"].values():
                for q in pts:
                    x = q[0]
                    if _integral(x):
                        rec.set_time("index", sequence=int(x))
                        rec.log([name, "curve", g, r["label"]], rr.Scalars([r["slope"] * float(x) + r["intercept"]]))
                break


def _query_prob(rr, rec, name, data):
    for g, p in data["panels"].items():
        for label, d in p.items():
            for t, v in enumerate(d["p"]):
                rec.set_time("index", sequence=t + 1)
                rec.log([name, "query-prob", g, label], rr.Scalars([v]))


def _q_vs_sims(rr, rec, name, data):
    for g, panel in data["panels"].items():
        for label, rows in panel.items():
            for sims, qn, qq, _ in rows:
                rec.set_time("index", sequence=int(sims))
                rec.log([name, "q-vs-sims", g, label, "Q(no query)"], rr.Scalars([qn]))
                rec.log([name, "q-vs-sims", g, label, "Q(query)"], rr.Scalars([qq]))


def _scatter(rr, rec, name, data):
    rec.set_time("index", sequence=0)
    for g, pts in data["panels"].items():
        for agent in dict.fromkeys(p["agent"] for p in pts):
            sel = [p for p in pts if p["agent"] == agent]
            rec.log([name, "scatter", g, agent],
                    rr.Points2D([[p["queries"], p["return"]] for p in sel],
                                labels=[_point_label(p["point"]) or agent for p in sel]))


def _query_pairs(rr, rec, name, data):
    for g, panel in data["panels"].items():
        for label, d in panel["series"].items():
            for (s, a), q in zip(panel["pairs"], d["queries"]):
                rec.set_time("index", sequence=0)
                rec.log([name, "query-pairs", g, label, f"({s}, {a})"], rr.Scalars([q]))


#: Report kind -> ``log(rr, recording, name, data)``; kinds without one (``tune``) are not recorded.
KIND_LOGGERS = {"table": _table, "curve": _curve, "query-prob": _query_prob, "q-vs-sims": _q_vs_sims,
                "scatter": _scatter, "query-pairs": _query_pairs}


class ReportRecorder:
    """Writes a report's numbers to a ``.rrd`` file (through a temporary file in the same
    folder, renamed at the end, so an interrupted report leaves no half recording)."""

    def record(self, path: str | Path, name: str, outputs: dict) -> Path:
        import rerun as rr

        from arlkit_viewer.recording_file import safe_application_id

        path = Path(path)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        rec = rr.RecordingStream(safe_application_id(f"arlkit-report-{name}"))
        try:
            rec.save(str(tmp))
            try:
                for kind, data in outputs.items():
                    log = KIND_LOGGERS.get(kind)
                    if log is not None:
                        log(rr, rec, name, data)
                rec.flush()
            finally:
                rec.disconnect()
            os.replace(tmp, path)
        except BaseException:  # no half recording left behind under the temporary name either
            if tmp.exists():
                tmp.unlink()
            raise
        return path
