"""Reports: Markdown tables, PNG figures and recordings from an experiment's results.

:func:`write_report` reads ``runs.jsonl`` and the ``experiment.json`` written beside it by
``arlkit reproduce``, validates both (a damaged or hand-edited file is one line naming the
file, the line and the field), and renders each report kind the experiment asks for (the
kinds are the modules of :mod:`arlkit.experiments.reports`). Recordings come from
``report-recorder`` components: the viewer plugin registers ``rerun``, which writes the
report's numbers as a Rerun recording; without it the report has no recording and says so.
Every file is written inside the output folder, whatever the experiment's name.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import attrs

from arlkit.errors import ArlkitError, ConfigError
from arlkit.experiments.files import (claim_folder, dumps_json, loads_json, os_error, output_path, read_text,
                                      safe_stem, write_text_atomic)
from arlkit.experiments.jsonl import read_records
from arlkit.experiments.reports import KINDS
from arlkit.experiments.reports.common import Index, ReportSpec, fmt_mean_sd, parse_paper_value
from arlkit.experiments.fields import is_scalar, is_var_value, or_none, table_field, table_of
from arlkit.experiments.spec import MODES, build, experiment_from_dict
from arlkit.params import param

__all__ = ["write_report", "load_results", "Results", "parse_paper_value", "fmt_mean_sd"]


# --- validating what the report reads -------------------------------------------------------
def _is_number(v) -> bool:
    return is_scalar(v) and not isinstance(v, (bool, str))


def _is_matrix(v) -> bool:
    if not isinstance(v, list) or not all(isinstance(row, list) for row in v):
        return False
    if len({len(row) for row in v}) > 1:
        return False
    return all(x is None or _is_number(x) for row in v for x in row)


def _is_trace(v) -> bool:
    return isinstance(v, list) and all(
        isinstance(e, dict) and isinstance(e.get("sims"), int) and not isinstance(e["sims"], bool)
        and 0 <= e["sims"] <= 2 ** 63 - 1 and or_none(_is_matrix)(e.get("root_q"))
        and or_none(_is_matrix)(e.get("root_visits"))
        for e in v)


@attrs.frozen
class _Record:
    """The fields of a run record that reports read (validation only; other keys are kept
    in the record and ignored)."""

    component_name = "record"
    required = ("group", "agent")
    group: str = table_field(None, "the group", lambda v: isinstance(v, str) and bool(v), "a non-empty string")
    agent: str = table_field(None, "the agent", lambda v: isinstance(v, str) and bool(v), "a non-empty string")
    point: dict = table_field(dict, "the grid values", table_of(is_scalar), "a table of grid values")
    group_point: dict | None = table_field(None, "the group's grid values", or_none(table_of(is_scalar)),
                                           "a table of grid values")
    mode: str = param("run", "run or first-decision", choices=MODES)
    return_: float | None = param(None, "the return", kind=float, optional=True)
    earned: float | None = param(None, "the earned reward", kind=float, optional=True)
    queries: float | None = param(None, "the number of queries", kind=float, ge=0, optional=True)
    wall_s: float | None = param(None, "the run time", kind=float, ge=0, optional=True)
    queried: list | None = table_field(None, "per-step query flags", or_none(
        lambda v: isinstance(v, list) and all(_is_number(x) and 0 <= x <= 1 for x in v)), "a list of 0/1 values")
    trace: list | None = table_field(None, "root statistics against simulations", or_none(_is_trace),
                                     "a list of {sims, root_q, root_visits} tables")


_RECORD_KEYS = {"group", "agent", "point", "group_point", "mode", "return", "earned", "queries", "wall_s",
                "queried", "trace"}


def _check_record(rec: dict, where: str):
    build(_Record, {k: v for k, v in rec.items() if k in _RECORD_KEYS}, where, rename={"return_": "return"})


@attrs.frozen
class _Meta:
    """The fields of ``experiment.json`` a report reads (others are ignored)."""

    component_name = "experiment.json"
    budget: str | None = param(None, "the budget", kind=str, optional=True)
    vars: dict = table_field(dict, "the variables", table_of(is_var_value), "a table of variable = value")
    tuned_source: str = param("", "where the tuned values came from", kind=str)
    command: str | None = param(None, "the command", kind=str, optional=True)
    machine: str | None = param(None, "the machine", kind=str, optional=True)


_META_KEYS = {"budget", "vars", "tuned_source", "command", "machine"}


def _saved_experiment(d: Any, where: str):
    """The experiment stored in ``experiment.json`` (also the layout older versions wrote)."""
    if isinstance(d, dict) and ({"reports", "tune_global", "source"} & set(d)):
        d = {k: v for k, v in d.items() if v is not None and k != "source"}
        if "reports" in d:
            d["report"] = d.pop("reports")
        if "tune_global" in d:
            d["tune"] = {"global": d.pop("tune_global")}
    return experiment_from_dict(d, f"{where} experiment")


@attrs.frozen
class Results:
    """A results folder, read and validated.

    spec: what the report needs of the experiment. meta: ``experiment.json``'s header fields
    (budget, vars, tuned_source, command, machine). records: the run records in file order
    (first of each key). folder: the folder holding ``runs.jsonl``.
    """

    spec: ReportSpec
    meta: _Meta
    records: list
    folder: Path


def load_results(path: str | Path) -> Results:
    """Read a results directory (or its ``runs.jsonl``) and its ``experiment.json``."""
    p = Path(path)
    if p.is_dir():
        jsonl = p / "runs.jsonl"
    elif p.suffix == ".jsonl" or p.is_file():
        jsonl = p
    else:
        raise ArlkitError(f"results {str(path)!r} not found (give a results directory or its runs.jsonl)")
    if not jsonl.exists():
        raise ArlkitError(f"no runs.jsonl in {str(p)!r}: run 'arlkit reproduce' first")
    records = list(read_records(jsonl).records.values())
    for rec in records:
        _check_record(rec, f"{jsonl}: record {rec['key']!r}")
    meta_path = jsonl.parent / "experiment.json"
    if meta_path.exists():
        where = str(meta_path)
        data = loads_json(read_text(meta_path, "experiment.json"), where)
        if not isinstance(data, dict):
            raise ConfigError(f"{where}: must hold a JSON object, got a {type(data).__name__}")
        meta = build(_Meta, {k: v for k, v in data.items() if k in _META_KEYS}, where)
        spec = ReportSpec.from_experiment(_saved_experiment(data.get("experiment"), where))
    else:  # guess from the records: a plain table (or Fig. 5's plot for first-decision runs)
        meta = _Meta()
        first = records[0] if records else {}
        name = first.get("experiment") if isinstance(first.get("experiment"), str) else jsonl.parent.name
        mode = first.get("mode", "run")
        spec = ReportSpec(name=name or "report", title=name or "report",
                          reports=("q-vs-sims",) if mode == "first-decision" else ("table",))
    return Results(spec=spec, meta=meta, records=records, folder=jsonl.parent)


# --- the report -----------------------------------------------------------------------------
def _header(res: Results) -> list[str]:
    spec, meta, records = res.spec, res.meta, res.records
    md = [f"# {spec.title}", ""]
    if spec.paper:
        md.append(f"Reproduces: {spec.paper}.")
    if spec.description:
        md += ["", spec.description]
    md += [""]
    facts = [f"experiment `{spec.name}`", f"{len(records)} runs"]
    if meta.budget:
        facts.append(f"budget `{meta.budget}`")
    wall = sum(float(r.get("wall_s") or 0.0) for r in records)
    facts.append(f"total run time {wall:.1f} s (summed over runs)")
    md.append("- " + ", ".join(facts))
    if meta.vars:
        md.append("- variables: " + ", ".join(f"`{k}={json.dumps(v)}`" for k, v in meta.vars.items()))
    if meta.tuned_source:
        md.append(f"- tuned hyperparameters: {meta.tuned_source}")
    if meta.command:
        md.append(f"- command: `{meta.command}`")
    if meta.machine:
        md.append(f"- machine: {meta.machine}")
    md.append("")
    if not records:
        md.append("No finished runs yet.")
    return md


def _figures(out_dir: Path, stem: str, spec: ReportSpec, outputs: dict, written: dict):
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        written["notes"].append("no PNG figures: matplotlib is not installed (pip install 'arlkit[plots]')")
        return
    for kind, data in outputs.items():
        draw = KINDS[kind].figure
        if draw is None:
            continue
        target = output_path(out_dir, f"{stem}-{kind}.png")
        tmp = out_dir / f".{stem}-{kind}.{os.getpid()}.tmp.png"
        try:
            drawn = draw(data, spec.title, tmp, spec.metric)
            if drawn:
                os.replace(tmp, target)
                written["pngs"].append(str(target))
        except OSError as err:
            raise os_error(err, f"write {target}") from None
        finally:
            if tmp.exists():
                tmp.unlink()


def _recordings(out_dir: Path, stem: str, spec: ReportSpec, outputs: dict, written: dict):
    from arlkit.registry import get_registry

    recorders = get_registry().components("report-recorder")
    if not recorders:
        written["notes"].append("no recording: no report recorder is registered (the viewer plugin, "
                                "arlkit_viewer, provides the Rerun one)")
        return
    for name, comp in sorted(recorders.items()):
        target = output_path(out_dir, f"{stem}{getattr(comp.config, 'file_suffix', '')}")
        try:
            comp.config().build().record(target, spec.name, outputs)
        except OSError as err:
            raise os_error(err, f"write {target}") from None
        except ArlkitError:
            raise
        except Exception as err:  # a plugin's failure: name it, keep the rest of the report
            first = (str(err).strip().splitlines() or [""])[0]
            written["notes"].append(f"report recorder {name!r} (plugin {comp.plugin}) failed: "
                                    f"{type(err).__name__}: {first}")
            continue
        written["recordings"][name] = str(target)
        if name == "rerun":
            written["rerun"] = str(target)


def write_report(results: str | Path, *, out: str | Path | None = None, plots: bool = True,
                 rerun: bool = True) -> dict[str, Any]:
    """Render every report kind of the experiment behind ``results``. Returns the paths
    written (``markdown``, ``pngs``, ``recordings`` and ``rerun``, ``tuned``) and ``notes``.
    ``rerun=False`` writes no recordings."""
    res = load_results(results)
    spec = res.spec
    if out is not None:
        out_dir = claim_folder(out, "--out")
    else:  # the results folder itself: what the report reads it never replaces
        out_dir = claim_folder(res.folder, "the results folder",
                               may_hold=("runs.jsonl", "runs.jsonl.lock", "experiment.json"))
    stem = safe_stem(spec.name)
    written: dict[str, Any] = {"pngs": [], "notes": [], "recordings": {}}
    md = _header(res)
    outputs: dict[str, Any] = {}
    idx = Index(spec, res.records)
    for kind in spec.reports if res.records else ():
        module = KINDS[kind]
        sec = module.section(idx, spec, budget=res.meta.budget) if kind == "tune" else module.section(idx, spec)
        md += sec.markdown
        written["notes"] += list(sec.notes)
        for name, value in sec.files.items():
            path = write_text_atomic(out_dir, name, dumps_json(value, indent=2) + "\n", sync=True)
            if name == "tuned.json":
                written["tuned"] = str(path)
        outputs[kind] = sec.data
    md_path = write_text_atomic(out_dir, "report.md", "\n".join(md).rstrip() + "\n")
    written["markdown"] = str(md_path)
    write_text_atomic(out_dir, "report.json", dumps_json(outputs, indent=1) + "\n")
    if plots and outputs:
        _figures(out_dir, stem, spec, outputs, written)
    if rerun and outputs:
        _recordings(out_dir, stem, spec, outputs, written)
    return written
