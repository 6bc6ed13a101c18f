"""Experiments: the paper's figures and Table 1 as data, a resumable runner, and reports.

    from arlkit.experiments import reproduce
    summary = reproduce("fig3", budget="smoke", out="results/fig3/smoke")

``reproduce`` loads an experiment file (a shipped name or a path; format in
``docs/experiments.md``), expands it for a budget into runs, skips those already in the
output's ``runs.jsonl``, runs the rest (local processes or Ray), appending each record as
it finishes, and writes the report (Markdown, PNG figures, a recording from each report
recorder plugin: the viewer's writes a Rerun ``.rrd``).

Modules: :mod:`~arlkit.experiments.spec` (the file model), :mod:`~arlkit.experiments.tuned`
(tuned.json), :mod:`~arlkit.experiments.plan` (expansion into runs),
:mod:`~arlkit.experiments.store` (runs.jsonl, locked), :mod:`~arlkit.experiments.jsonl`
(its reader), :mod:`~arlkit.experiments.runner` (executors),
:mod:`~arlkit.experiments.execute` (one run), :mod:`~arlkit.experiments.provenance`,
:mod:`~arlkit.experiments.report` and :mod:`~arlkit.experiments.reports` (one module per
report kind), :mod:`~arlkit.experiments.files` (reading and writing files safely).
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path
from typing import Any, Mapping

import attrs

from arlkit.errors import ConfigError
from arlkit.experiments.files import claim_folder, loads_json, read_text, safe_stem, write_text_atomic
from arlkit.experiments.jsonl import read_records
from arlkit.experiments.plan import MAX_PLAN_RUNS, Cell, plan, plan_size, run_seed
from arlkit.experiments.provenance import code_change, current_provenance
from arlkit.experiments.report import load_results, write_report
from arlkit.experiments.runner import EXECUTORS, execute_cells
from arlkit.experiments.spec import Experiment, experiment_path, load_experiment, shipped_experiments
from arlkit.experiments.store import ResultStore, check_compatible
from arlkit.experiments.tuned import TunedFile, load_tuned

__all__ = ["reproduce", "load_experiment", "plan", "plan_size", "shipped_experiments", "experiment_path",
           "write_report", "load_results", "load_tuned", "default_out", "Experiment", "Cell", "ResultStore",
           "TunedFile", "execute_cells", "run_seed", "EXECUTORS", "MAX_PLAN_RUNS"]


#: What a folder not marked as arlkit's may hold and still be adopted: the result store
#: appends to runs.jsonl and never replaces it (ResultStore adopts such a folder too).
_STORE_FILES = ("runs.jsonl", "runs.jsonl.lock")


def default_out(name: str, budget: str, root: str | Path = "results") -> Path:
    return Path(root) / name / budget


def _machine() -> str:
    return f"{platform.machine()} {platform.system()}, {os.cpu_count()} CPUs, Python {platform.python_version()}"


def _recorded_meta(out_dir: Path):
    """The provenance ``experiment.json`` holds (None if it is unreadable or has none;
    ``False`` if there is no such file: the runs were not written by ``reproduce``, and
    there is no claim to check) and the earlier provenances it lists."""
    path = out_dir / "experiment.json"
    if not path.exists():
        return False, []
    try:
        data = loads_json(read_text(path, "experiment.json"), str(path))
    except ConfigError:
        return None, []
    if not isinstance(data, dict):
        return None, []
    earlier = data.get("earlier_provenance")
    return data.get("provenance"), earlier if isinstance(earlier, list) else []


def reproduce(experiment: str | Path, *, budget: str | None = None, out: str | Path | None = None,
              workers: int = 1, executor: str = "local", agents: list[str] | None = None,
              groups: list[str] | None = None, overrides: Mapping[str, Any] | None = None,
              tuned: str | Path | None = None, fresh: bool = False, progress: bool | None = None,
              report: bool = True, plots: bool = True, rerun: bool = True, command: str | None = None,
              dry_run: bool = False, allow_code_change: bool = False) -> dict[str, Any]:
    """Run (or resume) an experiment and write its report. Returns a summary dict.

    ``budget=None`` means ``small`` if the file defines it, else ``paper`` (the ``[vars]``).
    Resuming a folder whose runs came from other code (see
    :mod:`~arlkit.experiments.provenance`) is refused unless ``allow_code_change``.
    """
    from arlkit.experiments.runner import Progress

    exp = load_experiment(experiment)
    if budget is None:
        budget = "small" if "small" in exp.budgets else "paper"
    out_dir = Path(out) if out is not None else default_out(exp.name, budget)
    tuned_data, tuned_source = load_tuned(exp, budget, out_dir, tuned)
    cells = plan(exp, budget, overrides=overrides, tuned=tuned_data, agents=agents, groups=groups)
    summary: dict[str, Any] = {"experiment": exp.name, "budget": budget, "out": str(out_dir),
                               "runs": len(cells), "tuned_source": tuned_source}
    jsonl = out_dir / "runs.jsonl"
    if dry_run:  # reads only: works on a read-only folder, never waits for a lock
        claim_folder(out_dir, may_hold=_STORE_FILES, check_only=True)
        done = 0
        if jsonl.exists() and not fresh:
            records = read_records(jsonl).records
            check_compatible(records, cells, jsonl)
            done = sum(c.key in records for c in cells)
        summary.update({"skipped": done, "ran": 0, "pending": len(cells) - done})
        return summary
    claim_folder(out_dir, may_hold=_STORE_FILES)
    provenance = current_provenance()
    started = time.perf_counter()
    stem = safe_stem(exp.name)
    # --fresh sets aside every file this command would replace: the report's too.
    replaced = ("experiment.json", "report.md", "report.json", "tuned.json", f"{stem}-*.png", f"{stem}.*")
    with ResultStore(jsonl).open(fresh=fresh, also_move=replaced) as store:
        check_compatible(store.records, cells, jsonl)
        recorded, earlier = _recorded_meta(out_dir)
        if store.records and recorded is not False:
            change = code_change(recorded, provenance)
            if change and not allow_code_change:
                raise ConfigError(f"{out_dir}: its {len(store.records)} finished runs came from other code "
                                  f"({change}); resume with that code, pass --allow-code-change to mix them, "
                                  f"or --fresh to start over")
            if change:
                earlier = earlier + [recorded]
        elif not store.records:
            earlier = []
        meta = {"experiment": exp.to_dict(), "source": exp.source, "budget": budget,
                "vars": exp.resolved_vars(budget, overrides), "overrides": dict(overrides or {}),
                "tuned_source": tuned_source, "tuned": attrs.asdict(tuned_data), "command": command,
                "machine": _machine(), "executor": executor, "workers": workers, "planned_runs": len(cells),
                "provenance": provenance}
        if earlier:
            meta["earlier_provenance"] = earlier
        write_text_atomic(out_dir, "experiment.json", json.dumps(meta, indent=2, default=str) + "\n", sync=True)
        summary["backups"] = [str(p) for p in store.backups]
        pending = [c for c in cells if c.key not in store.records]
        summary["skipped"] = len(cells) - len(pending)
        bar = Progress(pending, done=summary["skipped"], total=len(cells), enabled=progress)
        ran = 0

        def on_result(rec):
            nonlocal ran
            store.append(rec)
            ran += 1
            bar.update(rec)

        try:
            execute_cells(pending, on_result=on_result, executor=executor, workers=workers)
        finally:
            bar.close()
            summary["ran"] = ran
            summary["wall_s"] = time.perf_counter() - started
        meta["wall_s_last_invocation"] = round(summary["wall_s"], 2)
        write_text_atomic(out_dir, "experiment.json", json.dumps(meta, indent=2, default=str) + "\n", sync=True)
    summary["jsonl"] = str(jsonl)
    if report:
        summary["report"] = write_report(out_dir, plots=plots, rerun=rerun)
    return summary
