"""The query probability per timestep across runs (the paper's Figs. 4 and 9) as a Rerun plot."""

from __future__ import annotations

import numpy as np

from arlkit.errors import ArlkitError

from arlkit_viewer.blueprint import query_probability_blueprint
from arlkit_viewer.recording_file import APPLICATION_ID, import_rerun, open_stream

__all__ = ["log_query_probability"]


def log_query_probability(target, queried, label: str, *, entity: str = "experiment/query_probability",
                          application_id: str = APPLICATION_ID, color=None):
    """Log, for one agent/setting ``label``, the fraction of runs that queried at each
    timestep (the paper's Figs. 4 and 9) on a ``timestep`` timeline.

    ``queried`` is ``[runs, T]`` (bool or 0/1). ``target`` is a path (a new ``.rrd`` file
    is written, with a blueprint showing the plot) or a ``rerun.RecordingStream`` (several
    labels can then share one plot). Entities: ``{entity}/{label}`` (the mean) and
    ``{entity}/{label}/runs`` is not logged; the number of runs is in the series name.
    Returns the stream (flushed; a stream it opened on a path is closed)."""
    rr = import_rerun()
    q = np.asarray(queried)
    if q.ndim != 2 or q.shape[0] < 1 or q.shape[1] < 1:
        raise ArlkitError(f"log_query_probability: queried must have shape [runs, T], got {q.shape}")
    if not np.isin(q, (0, 1)).all():
        raise ArlkitError("log_query_probability: queried must hold 0/1 (or bool) values")
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in str(label)) or "series"
    own = not hasattr(target, "log")
    rec, pending = open_stream(target, application_id, query_probability_blueprint(entity)) if own else (target, None)
    prob = q.astype(np.float64).mean(axis=0)
    ent = f"{entity.strip('/')}/{safe}"
    style = rr.SeriesLines(names=f"{label} ({q.shape[0]} runs)", **({"colors": [color]} if color else {}))
    rec.log(ent, style, static=True)
    rec.send_columns(ent, indexes=[rr.TimeColumn("timestep", sequence=np.arange(q.shape[1]))],
                     columns=rr.Scalars.columns(scalars=prob))
    rec.flush()
    if own:
        rec.disconnect()
        pending.commit()
    return rec
