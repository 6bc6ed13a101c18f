"""Experiments: the paper's figures and Table 1 as data, a resumable runner, and reports.

    from arlkit.experiments import reproduce
    summary = reproduce("fig3", budget="smoke", out="results/fig3/smoke")

``reproduce`` loads an experiment file (a shipped name or a path; format in
``docs/experiments.md``), expands it for a budget into runs, skips those already in the
output's ``runs.jsonl``, runs the rest (local processes or Ray), appending each record as
it finishes, and writes the report (Markdown, PNG figures, a Rerun recording).
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path
from typing import Any, Mapping

from arlkit.errors import ConfigError
from arlkit.experiments.spec import (Cell, Experiment, load_experiment, plan, shipped_experiments,
                                     experiment_path, run_seed)
from arlkit.experiments.runner import ResultStore, check_compatible, execute_cells, EXECUTORS
from arlkit.experiments.report import write_report, load_results

__all__ = ["reproduce", "load_experiment", "plan", "shipped_experiments", "experiment_path", "write_report",
           "load_results", "load_tuned", "default_out", "Experiment", "Cell", "ResultStore", "execute_cells",
           "run_seed", "EXECUTORS", "BUDGETS"]

#: The budgets every shipped experiment defines.
BUDGETS = ("smoke", "small", "paper")


def default_out(name: str, budget: str, root: str | Path = "results") -> Path:
    return Path(root) / name / budget


def load_tuned(exp: Experiment, budget: str, out: Path, tuned_path: str | Path | None = None
               ) -> tuple[dict, str]:
    """The tuned hyperparameters an experiment reads, and a sentence saying where from.

    ``tuned_path`` if given; else ``<results root>/<exp.tuned>/<budget>/tuned.json`` beside
    this experiment's own results directory; else none (the file's ``[vars]`` defaults).
    """
    if tuned_path is not None:
        p = Path(tuned_path)
        if not p.is_file():
            raise ConfigError(f"--tuned: {str(p)!r} does not exist")
    elif exp.tuned:
        p = out.parent.parent / exp.tuned / budget / "tuned.json"
        if not p.is_file():
            return {}, (f"none found at {p}: using the defaults in {Path(exp.source).name} "
                        f"(run 'arlkit reproduce {exp.tuned} --budget {budget}' first)")
    else:
        return {}, ""
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise ConfigError(f"tuned file {str(p)!r} is not valid JSON: {err}") from None
    if not isinstance(data, dict) or not isinstance(data.get("params", {}), dict):
        raise ConfigError(f"tuned file {str(p)!r} must hold {{\"params\": {{...}}, \"per_group\": {{...}}}}")
    params = ", ".join(f"{k}={v}" for k, v in data.get("params", {}).items())
    return data, f"from {p} ({params})"


def _machine() -> str:
    return f"{platform.machine()} {platform.system()}, {os.cpu_count()} CPUs, Python {platform.python_version()}"


def reproduce(experiment: str | Path, *, budget: str | None = None, out: str | Path | None = None,
              workers: int = 1, executor: str = "local", agents: list[str] | None = None,
              groups: list[str] | None = None, overrides: Mapping[str, Any] | None = None,
              tuned: str | Path | None = None, fresh: bool = False, progress: bool | None = None,
              report: bool = True, plots: bool = True, rerun: bool = True, command: str | None = None,
              dry_run: bool = False) -> dict[str, Any]:
    """Run (or resume) an experiment and write its report. Returns a summary dict.

    ``budget=None`` means ``small`` if the file defines it, else ``paper`` (the ``[vars]``).
    """
    exp = load_experiment(experiment)
    if budget is None:
        budget = "small" if "small" in exp.budgets else "paper"
    out_dir = Path(out) if out is not None else default_out(exp.name, budget)
    tuned_data, tuned_source = load_tuned(exp, budget, out_dir, tuned)
    cells = plan(exp, budget, overrides=overrides, tuned=tuned_data, agents=agents, groups=groups)
    summary: dict[str, Any] = {"experiment": exp.name, "budget": budget, "out": str(out_dir),
                               "runs": len(cells), "tuned_source": tuned_source}
    jsonl = out_dir / "runs.jsonl"
    if dry_run:
        done = 0
        if jsonl.is_file() and not fresh:
            with ResultStore(jsonl) as store:
                check_compatible(store, cells)
                done = sum(c.key in store.records for c in cells)
        summary.update({"skipped": done, "ran": 0, "pending": len(cells) - done})
        return summary
    out_dir.mkdir(parents=True, exist_ok=True)
    if fresh and jsonl.exists():
        jsonl.rename(jsonl.with_name(f"runs.{time.strftime('%Y%m%d-%H%M%S')}.jsonl.old"))
    meta = {"experiment": exp.to_dict(), "budget": budget,
            "vars": exp.resolved_vars(budget, overrides), "overrides": dict(overrides or {}),
            "tuned_source": tuned_source, "tuned": tuned_data, "command": command, "machine": _machine(),
            "executor": executor, "workers": workers, "planned_runs": len(cells)}
    from arlkit.experiments.runner import Progress

    started = time.perf_counter()
    with ResultStore(jsonl) as store:
        check_compatible(store, cells)
        (out_dir / "experiment.json").write_text(json.dumps(meta, indent=2, default=str) + "\n", encoding="utf-8")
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
    (out_dir / "experiment.json").write_text(json.dumps(meta, indent=2, default=str) + "\n", encoding="utf-8")
    summary["jsonl"] = str(jsonl)
    if report:
        summary["report"] = write_report(out_dir, plots=plots, rerun=rerun)
    return summary
