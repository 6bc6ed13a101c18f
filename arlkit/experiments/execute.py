"""Executing one run (a :class:`~arlkit.experiments.spec.Cell`) and turning it into a record.

:func:`execute_cell` is what every executor calls, in this process, in a worker process
or on a Ray node: it takes and returns plain dicts, and its result depends only on the
cell (its specs and seed), never on where or alongside what it runs.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from arlkit.errors import ArlkitError
from arlkit.observers import Observer

__all__ = ["execute_cell", "RootTrace"]


def _finite(cell: dict, what: str, value: float) -> float:
    """``value`` if finite; a non-finite result (a reward scale or cost so large that sums
    overflow float64) is refused here, naming the run, rather than recorded."""
    v = float(value)
    if not math.isfinite(v):
        raise ArlkitError(f"run {cell['key']!r}: its {what} is {v}, not a finite number (the rewards or the "
                          f"query cost are too large for float64); nothing was recorded for it")
    return v


def _jsonable_scalar(v: Any):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, str):
        return v
    return None


def _summary(extra: dict) -> dict:
    """The scalar entries of an agent's summary (arrays are left out: records stay small)."""
    out = {}
    for k, v in (extra or {}).items():
        s = _jsonable_scalar(v)
        if s is not None or v is None:
            out[str(k)] = s
    return out


def _matrix(x) -> list | None:
    """``[2, A]`` root statistics as lists; NaN (an untried edge) becomes null. An infinite
    entry is kept as is and refused by the caller's check."""
    if x is None:
        return None
    a = np.asarray(x, dtype=np.float64)
    return [[(None if math.isnan(v) else float(v)) for v in row] for row in np.atleast_2d(a)]


def _check_matrices(cell: dict, trace: list[dict]):
    for entry in trace:
        for what in ("root_q", "root_visits"):
            for row in entry.get(what) or ():
                for v in row:
                    if v is not None:
                        _finite(cell, f"{what} after {entry['sims']} simulations", v)


class RootTrace(Observer):
    """Records the root's ``root_q``/``root_visits`` (``[2, A]``) after every chunk of
    simulations of the first search (fig. 5: Q(query) and Q(no query) against simulations)."""

    def __init__(self, chunk_sims: int):
        self.chunk_sims = int(chunk_sims)
        self.trace: list[dict] = []

    def on_search_chunk(self, t, sims_done, tree, root):
        if t != 0:
            return
        self.trace.append({"sims": int(sims_done), "root_q": _matrix(root.get("root_q")),
                           "root_visits": _matrix(root.get("root_visits"))})


def execute_cell(cell: dict) -> dict:
    """Run one cell and return its JSON-ready record (see ``docs/experiments.md``)."""
    from arlkit import make_problem
    from arlkit.agents.base import resolve_for_task
    from arlkit.registry import get_registry
    from arlkit.resolved import run_config

    reg = get_registry()
    env_config = reg.config("environment", cell["env_spec"])  # each spec parsed once, the tree resolved once
    problem = make_problem(env_config, episodes=cell.get("episodes"), steps=cell.get("steps"), cost=cell.get("cost"))
    task = problem.task()
    config = resolve_for_task(reg.config("agent", cell["agent_spec"]), task, reg)
    record = {
        "key": cell["key"], "experiment": cell["experiment"], "group": cell["group"], "agent": cell["agent"],
        "point": cell["point"], "group_point": cell["group_point"], "rep": cell["rep"], "seed": cell["seed"],
        "env_spec": cell["env_spec"],
        "agent_spec": cell["agent_spec"], "episodes": cell.get("episodes"), "steps": cell.get("steps"),
        "cost": cell.get("cost"), "mode": cell["mode"], "horizon": int(problem.horizon),
        "query_cost": 0.0 if problem.regular_rl else float(problem.query_cost),
        # What ran: every key's value actually used, parts included (arlkit.resolved).
        "config": run_config(env_config, config, problem, reg, task=task),
    }
    if cell["mode"] == "first-decision":
        record.update(_first_decision(problem, config, cell))
        return record
    from arlkit.runner import run

    result = run(problem, config, seed=int(cell["seed"]), agent_name=cell["agent_spec"])
    record.update({"return": _finite(cell, "return", result.total_return),
                   "earned": _finite(cell, "earned reward", result.earned),
                   "queries": int(result.queries), "wall_s": round(float(result.wall_s), 4)})
    for name in cell.get("record", ()):
        arr = getattr(result, name)
        record[name] = arr.astype(int).tolist() if name != "rewards" else [
            _finite(cell, f"reward at step {t}", v) for t, v in enumerate(arr)]
    record["summary"] = _summary(result.extra)
    return record


def _first_decision(problem, config, cell) -> dict:
    """Only the first real decision: the root statistics after each chunk of simulations."""
    from arlkit.registry import build_component
    from arlkit.runner import derive_seeds

    _, agent_seed = derive_seeds(int(cell["seed"]))
    task = problem.task()
    oracle = problem if getattr(config, "needs_oracle", False) else None
    started = time.perf_counter()
    agent = build_component(config, task, agent_seed, oracle=oracle)
    tracer = RootTrace(cell.get("chunk_sims") or 0)
    if hasattr(agent, "attach_observers"):
        agent.attach_observers([tracer])
    decision, info = agent.action_info(0, int(problem.start_state))
    wall = time.perf_counter() - started
    root_q = info.get("root_q")
    if root_q is None:
        raise ArlkitError(f"mode first-decision needs a planner that reports root_q; agent "
                          f"{cell['agent_spec']!r} does not")
    final = {"sims": int(info.get("sims") or 0), "root_q": _matrix(root_q),
             "root_visits": _matrix(info.get("root_visits"))}
    if not final["sims"] and final["root_visits"] is not None:
        final["sims"] = int(np.nansum(np.asarray(info["root_visits"], dtype=float)))
    trace = tracer.trace  # the planner reports after every chunk and after the search
    if not trace or trace[-1]["sims"] != final["sims"]:
        trace = trace + [final]
    _check_matrices(cell, trace)
    return {"decision": [int(bool(decision[0])), int(decision[1])], "trace": trace,
            "wall_s": round(wall, 4), "num_actions": int(problem.num_actions[problem.start_state])}
