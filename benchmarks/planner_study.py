"""The planner-defaults study (issue 10, item 5): named candidates on named rows, resumably.

    python benchmarks/planner_study.py run CANDIDATE ROW [ROW ...]   # skips rows already recorded
    python benchmarks/planner_study.py table [--rows ROW [ROW ...]] [--candidates A,B]
    python benchmarks/planner_study.py list                           # candidates and row sets
    python benchmarks/planner_study.py speed [--old paper --new defaults] # cost per transition, same run

A candidate is a pair of agent specs (without ``sims``): the ``bamcp++`` one for the ARL rows
and the ``bamcp`` one for Double-Loop (regular RL). The candidates that stand for settings
other than the current defaults are written on top of ``bamcp++-paper`` / ``bamcp-paper``,
whose parts are pinned, so that a candidate means the same algorithm before and after the
defaults change; ``defaults`` is plain ``bamcp++`` / ``bamcp`` (whatever the installed
defaults are: its records carry the spec and the git commit they ran on).

A row is ``KIND:key=value,...``:

- ``bandit:T=15,sims=200000,draws=100,seed=0``: :func:`arlkit.evaluate` against the exact
  Bayes-optimal policy on ``draws`` two-arm bandits drawn from the Beta(0.5, 0.5) prior (the
  same as ``arlkit evaluate --env bandit --agent SPEC --episodes T --draws N --seed S
  --workers 2``; the record also keeps the per-draw returns, so candidates can be paired).
- ``rootq:T=15,sims=200000,runs=20``: only the first real step of the T-trial bandit, from
  the prior, searched ``runs`` times (seeds 0..runs-1): the mean root Q of the best query
  and best non-query edge against the exact Q* (``bayes-optimal``'s ``q_exact``).
- ``late-fork:sims=200000,seeds=10``: Late Fork N = 4, 30 episodes, known transitions, seeds
  0..seeds-1 (as ``benchmarks/quality.py``).
- ``rand-25:sims=5000``: Table 1's Rand-25 group on its own seeds (the 25 cells that
  ``arlkit reproduce table1 --budget small --groups Rand-25 --agents BAMCP++`` plans, with
  the candidate's spec in place of ``bamcp++-paper:u=3,k=10``).
- ``double-loop:sims=10000,seeds=4``: Double-Loop L = 4, 1000 steps, regular RL, the
  candidate's ``bamcp`` spec, seeds 0..seeds-1.

Each row runs in a subprocess with two worker processes at ``nice -n 10``; its CPU time
(every descendant's user + system time, collected by making this script their subreaper)
and wall time go into the record. Records are JSON lines in
``docs/results/planner-study/<kind>.jsonl``.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import resource
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "results" / "planner-study"
WORKERS = int(os.environ.get("ARLKIT_STUDY_WORKERS", "2"))  # processes for the runs of one row

# name -> (bamcp++ spec, bamcp spec), both without sims. The old defaults (the paper's parts,
# u = 3, k = 10, temperature 0.1, max-q) are "paper".
PP = "bamcp++-paper"
BP = "bamcp-paper"
CANDIDATES: dict[str, tuple[str, str]] = {
    "defaults": ("bamcp++", "bamcp"),
    "paper": (f"{PP}:u=3", f"{BP}:u=3"),
    "paper-u20": (f"{PP}:u=20", f"{BP}:u=20"),
}


#: The exact Bayes-optimal agent run through the same rows: the harness's noise floor (its
#: ratio is 100 % in expectation; bandit rows only).
EXACT = "bayes-optimal"
CANDIDATES[EXACT] = (EXACT, EXACT)


def _add(name, pp_keys, bp_keys=None):
    CANDIDATES[name] = (f"{PP}:{pp_keys}", f"{BP}:{bp_keys if bp_keys is not None else pp_keys}")


# screening grid: selection x backup x decision (see the README's "Planner quality")
for _u in ("0.25", "0.5", "1", "2"):
    _add(f"mm{_u}", f"selection=minmax,u_norm={_u}")
for _u in ("0.5", "1"):
    for _mv in ("10", "50"):
        _add(f"mm{_u}-max{_mv}", f"selection=minmax,u_norm={_u},backup=bellman,min_visits={_mv}")
        _add(f"mm{_u}-p4-{_mv}", f"selection=minmax,u_norm={_u},backup=bellman,power=4,min_visits={_mv}")

for _extra, _tag in (("decision=max-visits", "mv"), ("decision=lcb", "lcb"), ("temperature=0.05", "t05"),
                     ("temperature=0.2", "t2"), ("temperature=0.02", "t02"), ("q_lr=0.3", "qlr3"),
                     ("temperature=0.05,q_lr=0.3", "t05-qlr3"), ("k=30", "k30"), ("range=siblings", "sib"), ("range=tree", "tree")):
    _add(f"mm0.5-{_tag}", f"selection=minmax,u_norm=0.5,{_extra}")

for _u in ("0.25", "1", "2", "4"):
    _add(f"mm{_u}-sib", f"selection=minmax,u_norm={_u},range=siblings")

# Q_pi (and Q_M) also learn on unqueried steps, from the posterior-mean reward (regular RL
# observes every reward, so the bamcp spec is the paper's)
_add("est", "learn_from=estimates", "u=3")
# est's targets are already expectations (posterior means), so they need no averaging (lr 1),
# and a colder softmax exploits them harder
_add("est-lr1", "learn_from=estimates,rollout_lr=1", "u=3")
_add("est-t05", "learn_from=estimates,temperature=0.05", "u=3")
_add("est-lr1-t05", "learn_from=estimates,rollout_lr=1,temperature=0.05", "u=3")
# UCB's constant scaled by the share of the search depth left (deep nodes explore less, so
# their means average in fewer exploratory returns)
_add("ud", "u=3,u_scale=depth")
_add("ud-est", "u=3,u_scale=depth,learn_from=estimates", "u=3,u_scale=depth")


def spec_with_sims(spec: str, sims: int) -> str:
    if spec == EXACT:  # no search: the row's sims do not apply
        return spec
    return f"{spec},sims={sims}" if ":" in spec else f"{spec}:sims={sims}"


# --- rows ---------------------------------------------------------------------------------------
ROW_KEYS = {
    "bandit": {"T": None, "sims": 200000, "draws": 100, "seed": 0},
    "rootq": {"T": None, "sims": 200000, "runs": 20},
    "late-fork": {"sims": 200000, "seeds": 10},
    "rand-25": {"sims": 5000},
    "double-loop": {"sims": 10000, "seeds": 4},
}

ROW_SETS = {
    "screen": [f"bandit:T={t},sims=20000" for t in (5, 15, 30, 50)],
    "bandit200k": [f"bandit:T={t}" for t in (5, 10, 15, 20, 30, 40, 50)],
    "bandit200k-seed1": [f"bandit:T={t},seed=1" for t in (5, 10, 15, 20, 30, 40, 50)],
    # for 'table' only: the two draw sets above pooled (200 draws a horizon)
    "bandit200k-pooled": [f"bandit:T={t},pool=2" for t in (5, 10, 15, 20, 30, 40, 50)],
    "rootq": [f"rootq:T={t},sims={s}" for t in (15, 30) for s in (20000, 200000)],
    "others": ["late-fork:sims=200000", "rand-25:sims=5000", "double-loop:sims=10000"],
}


def parse_row(text: str) -> tuple[str, dict]:
    """``KIND:key=value,...`` -> (kind, every key with its default filled in)."""
    kind, _, rest = text.partition(":")
    if kind not in ROW_KEYS:
        raise SystemExit(f"planner_study: unknown row kind {kind!r}; kinds: {', '.join(ROW_KEYS)}")
    keys = dict(ROW_KEYS[kind])
    for item in filter(None, rest.split(",")):
        k, _, v = item.partition("=")
        if k not in keys:
            raise SystemExit(f"planner_study: row {kind} has no key {k!r}; keys: {', '.join(keys)}")
        keys[k] = int(v)
    missing = [k for k, v in keys.items() if v is None]
    if missing:
        raise SystemExit(f"planner_study: row {text!r} needs {', '.join(missing)}")
    return kind, keys


def row_id(kind: str, keys: dict) -> str:
    return kind + ":" + ",".join(f"{k}={v}" for k, v in keys.items())


# --- the row runners (in the subprocess) -----------------------------------------------------------
def _run_one(job):
    """One arlkit run in a worker: (return, queries, per-step queried flags, CPU seconds)."""
    env, episodes, steps, spec, seed = job
    from arlkit import make_agent_config, make_problem, run

    t0 = time.process_time()
    problem = make_problem(env, episodes=episodes, steps=steps)
    res = run(problem, make_agent_config(spec), seed=seed, agent_name=spec)
    return float(res.total_return), int(res.queries), res.queried.astype(int).tolist(), time.process_time() - t0


def _first_step(job):
    """The root statistics of the first search of the T-trial bandit (from the prior)."""
    T, spec, seed = job
    from arlkit import make_agent_config, make_problem

    problem = make_problem("bandit", episodes=T)
    agent = make_agent_config(spec).build(problem.task(), seed)
    decision, info = agent.action_info(0, problem.start_state)
    return (np.nan_to_num(info["root_q"], nan=-np.inf).tolist(), info["root_visits"].tolist(),
            bool(decision.query))


def _pool_map(fn, jobs):
    with ProcessPoolExecutor(min(WORKERS, len(jobs))) as ex:
        return list(ex.map(fn, jobs))


def _runs_record(out) -> dict:
    rets = np.array([o[0] for o in out])
    return {"returns": rets.tolist(), "queries": [o[1] for o in out], "mean": float(rets.mean()),
            "sd": float(rets.std(ddof=1)) if len(rets) > 1 else 0.0, "n": len(rets),
            "mean_queries": float(np.mean([o[1] for o in out]))}


def _bandit_run(job):
    """One evaluate draw (as arlkit.evaluate's worker runs it), keeping the actions taken."""
    problem, spec, run_seed = job
    from arlkit.registry import get_registry
    from arlkit.runner import run

    res = run(problem, get_registry().config("agent", spec), seed=run_seed, agent_name=spec)
    return float(res.total_return), int(res.queries), res.actions.tolist(), res.queried.astype(int).tolist()


def _ratios(returns, expected, bayes, bayes_swapped) -> dict:
    """The agent's return against the Bayes policy's over the draws, per-draw arrays in:
    the plain ratio of means with its paired SE, and the variance-reduced one."""
    sym = 0.5 * (bayes + bayes_swapped)
    diff, vr_diff = returns - bayes, expected - sym
    root_n = math.sqrt(len(returns))
    return {"return": float(returns.mean()), "bayes_optimal": float(bayes.mean()), "diff": float(diff.mean()),
            "se": float(diff.std(ddof=1) / root_n), "ratio": float(returns.mean() / bayes.mean()),
            "ratio_se": float(diff.std(ddof=1) / root_n / bayes.mean()),
            "vr_ratio": float(expected.mean() / sym.mean()),
            "vr_ratio_se": float(vr_diff.std(ddof=1) / root_n / sym.mean())}


def _bandit_row(spec: str, keys: dict) -> dict:
    """``arlkit evaluate --env bandit --episodes T --draws N --seed S``, draw by draw exactly as
    :func:`arlkit.evaluate` does it (the same problems, run seeds and returns), plus a
    lower-variance estimate of the same ratio: the agent's return given its actions
    (sum of the chosen arms' means minus c per query; unbiased, since each reward's
    expectation given the past and the action is its arm's mean) against the Bayes policy's
    expected return averaged over the draw and its arms swapped (the same expectation under
    the exchangeable prior; the agent breaks the prior's ties at random, the solver towards
    arm 0)."""
    from arlkit import make_problem
    from arlkit.agents.base import build_belief
    from arlkit.evaluation import draw_seeds, draw_problem
    from arlkit.registry import get_registry

    reg = get_registry()
    T, draws, seed = keys["T"], keys["draws"], keys["seed"]
    problem = make_problem("bandit", episodes=T)
    ref = reg.config("agent", "bayes-optimal")
    task = problem.task()
    solution = ref.solution(task)
    prior = build_belief(reg, ref, task).rewards
    jobs, bayes, bayes_swapped, bayes_q = [], np.zeros(draws), np.zeros(draws), np.zeros(draws)
    for i in range(draws):
        rng, run_seed = draw_seeds(seed, i)
        drawn = draw_problem(problem, prior, rng)
        fwd = solution.evaluate(drawn.reward_means)
        bayes[i], bayes_q[i] = fwd.expected_return, fwd.expected_queries
        bayes_swapped[i] = solution.evaluate(drawn.reward_means[:, ::-1].copy()).expected_return
        jobs.append((drawn, spec, run_seed))
    out = _pool_map(_bandit_run, jobs)
    returns = np.array([o[0] for o in out])
    queries = np.array([o[1] for o in out], dtype=float)
    means = np.array([j[0].reward_means[0] * j[0].reward_scale[0] for j in jobs])  # [draws, A]
    expected = np.array([means[d, o[2]].sum() for d, o in enumerate(out)]) - problem.query_cost * queries
    return {"spec": spec, **_ratios(returns, expected, bayes, bayes_swapped), "queries": float(queries.mean()),
            "bayes_queries": float(bayes_q.mean()), "prior_value": float(solution.prior_value), "draws": draws,
            "episodes": T, "seed": seed,
            "returns_per_draw": returns.tolist(), "expected_per_draw": expected.round(6).tolist(),
            "queries_per_draw": queries.tolist(), "bayes_per_draw": bayes.round(6).tolist(),
            "bayes_swapped_per_draw": bayes_swapped.round(6).tolist(),
            "command": f"arlkit evaluate --env bandit --agent {spec} --episodes {T} --draws {draws} --seed {seed} "
                       f"--workers {WORKERS}"}


def run_row(cand: str, kind: str, keys: dict) -> dict:
    pp, bp = CANDIDATES[cand]
    sims = keys["sims"]
    if kind == "bandit":
        return _bandit_row(spec_with_sims(pp, sims), keys)
    if kind == "rootq":
        from arlkit import make_agent_config, make_problem

        spec = spec_with_sims(pp, sims)
        T = keys["T"]
        problem = make_problem("bandit", episodes=T)
        exact = make_agent_config("bayes-optimal").build(problem.task(), 0)
        q_star = exact.action_info(0, problem.start_state)[1]["q_exact"]
        out = _pool_map(_first_step, [(T, spec, s) for s in range(keys["runs"])])
        q = np.array([o[0] for o in out])  # [runs, 2, A]
        best_no, best_q = q[:, 0, :].max(axis=1), q[:, 1, :].max(axis=1)
        n = len(out)
        return {"spec": spec, "q_star_no_query": float(q_star[0].max()), "q_star_query": float(q_star[1].max()),
                "q_no_query": float(best_no.mean()), "q_no_query_se": float(best_no.std(ddof=1) / math.sqrt(n)),
                "q_query": float(best_q.mean()), "q_query_se": float(best_q.std(ddof=1) / math.sqrt(n)),
                "gap": float((best_q - best_no).mean()),
                "gap_se": float((best_q - best_no).std(ddof=1) / math.sqrt(n)),
                "query_first": float(np.mean([o[2] for o in out])), "runs": n,
                "root_visits_mean": np.mean([o[1] for o in out], axis=0).tolist()}
    if kind == "late-fork":
        spec = spec_with_sims(pp, sims)
        out = _pool_map(_run_one, [("late-fork:n=4", 30, None, spec, s) for s in range(keys["seeds"])])
        states_queried = None
        return {"spec": spec, **_runs_record(out), "states_queried": states_queried,
                "command": f"python benchmarks/quality.py --env late-fork:n=4 --episodes 30 --agent {spec} "
                           f"--seeds {keys['seeds']}"}
    if kind == "double-loop":
        spec = spec_with_sims(bp, sims)
        out = _pool_map(_run_one, [("double-loop:l=4", None, 1000, spec, s) for s in range(keys["seeds"])])
        return {"spec": spec, **_runs_record(out),
                "command": f"python benchmarks/quality.py --env double-loop:l=4 --steps 1000 --agent {spec} "
                           f"--seeds {keys['seeds']}"}
    if kind == "rand-25":
        from arlkit.experiments.plan import plan
        from arlkit.experiments.spec import load_experiment

        spec = spec_with_sims(pp, sims)
        cells = plan(load_experiment("table1"), "small", groups=["Rand-25"], agents=["BAMCP++"],
                     overrides={"sims": sims})
        jobs = [(c.env_spec, c.episodes, c.steps, spec, c.seed) for c in cells]
        out = _pool_map(_run_one, jobs)
        return {"spec": spec, **_runs_record(out), "seeds": [c.seed for c in cells],
                "envs": [c.env_spec for c in cells],
                "table1_spec_replaced": cells[0].agent_spec}
    raise AssertionError(kind)


# --- the parent: subprocess per row, CPU time, JSONL ------------------------------------------------
def _become_subreaper():
    """Orphaned descendants (a forkserver outliving its parent) are re-parented to us, so
    their CPU time reaches RUSAGE_CHILDREN when we reap them."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(36, 1, 0, 0, 0)  # PR_SET_CHILD_SUBREAPER
    except (OSError, AttributeError):
        pass


def _reap_orphans(wait_s: float = 5.0):
    deadline = time.time() + wait_s
    while time.time() < deadline:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            time.sleep(0.1)


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _git_commit() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True).stdout
        return head.strip() + ("+dirty" if dirty.strip() else "")
    except OSError:
        return "unknown"


def load(kind: str) -> list[dict]:
    path = OUT / f"{kind}.jsonl"
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # a torn last line
    return out


def cmd_run(cand: str, rows: list[str]):
    if cand not in CANDIDATES:
        raise SystemExit(f"planner_study: unknown candidate {cand!r}; see 'list'")
    expanded = [r for row in rows for r in ROW_SETS.get(row, [row])]
    _become_subreaper()
    OUT.mkdir(parents=True, exist_ok=True)
    for text in expanded:
        kind, keys = parse_row(text)
        rid = row_id(kind, keys)
        if any(r["candidate"] == cand and r["row"] == rid for r in load(kind)):
            print(f"{cand} {rid}: already recorded", flush=True)
            continue
        cpu0, t0 = _children_cpu(), time.time()
        proc = subprocess.run(["nice", "-n", "10", sys.executable, __file__, "_row", cand, rid],
                              capture_output=True, text=True)
        _reap_orphans()
        if proc.returncode != 0:
            sys.stderr.write(proc.stderr)
            raise SystemExit(f"planner_study: {cand} {rid} failed (exit {proc.returncode})")
        rec = json.loads(proc.stdout.strip().splitlines()[-1])
        rec.update({"candidate": cand, "row": rid, "kind": kind, **{f"row_{k}": v for k, v in keys.items()},
                    "cpu_s": round(_children_cpu() - cpu0, 1), "wall_s": round(time.time() - t0, 1),
                    "commit": _git_commit(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())})
        with open(OUT / f"{kind}.jsonl", "a") as f:
            f.write(json.dumps(rec) + "\n")
            f.flush()
            os.fsync(f.fileno())
        print(f"{cand} {rid}: {summary(rec)}  (cpu {rec['cpu_s']} s, wall {rec['wall_s']} s)", flush=True)


def summary(rec: dict) -> str:
    k = rec["kind"]
    if k == "bandit":
        return (f"{100 * rec['ratio']:.1f} % [{100 * rec['ratio_se']:.1f}] (vr {100 * rec['vr_ratio']:.1f} "
                f"[{100 * rec['vr_ratio_se']:.1f}])  return {rec['return']:.3f} "
                f"vs {rec['bayes_optimal']:.3f}, queries {rec['queries']:.2f} (Bayes {rec['bayes_queries']:.2f})")
    if k == "rootq":
        return (f"Q(query) {rec['q_query']:.3f} [{rec['q_query_se']:.3f}] vs Q* {rec['q_star_query']:.3f}; "
                f"Q(no query) {rec['q_no_query']:.3f} [{rec['q_no_query_se']:.3f}] vs Q* "
                f"{rec['q_star_no_query']:.3f}; gap {rec['gap']:+.3f} [{rec['gap_se']:.3f}]; "
                f"queries first {rec['query_first']:.2f}")
    return f"{rec['mean']:.2f}[{rec['sd']:.2f}] n={rec['n']}, queries {rec['mean_queries']:.2f}"


def cell(rec: dict | None) -> str:
    if rec is None:
        return ""
    k = rec["kind"]
    if k == "bandit":
        return (f"{100 * rec['ratio']:.1f} [{100 * rec['ratio_se']:.1f}] / {100 * rec['vr_ratio']:.1f} "
                f"[{100 * rec['vr_ratio_se']:.1f}] q{rec['queries']:.1f}")
    if k == "rootq":
        return f"{rec['q_query'] - rec['q_star_query']:+.2f} / {rec['q_no_query'] - rec['q_star_no_query']:+.2f} " \
               f"({rec['gap']:+.3f})"
    return f"{rec['mean']:.2f}[{rec['sd']:.1f}] n={rec['n']}"


def pooled_bandit(records: list[dict]) -> dict:
    """One bandit record from several (the same candidate and row on other draw seeds): the
    per-draw numbers concatenated, the ratios and SEs recomputed over all the draws."""
    cat = {k: np.concatenate([np.asarray(r[k], dtype=float) for r in records])
           for k in ("returns_per_draw", "expected_per_draw", "queries_per_draw", "bayes_per_draw",
                     "bayes_swapped_per_draw")}
    ratios = _ratios(cat["returns_per_draw"], cat["expected_per_draw"], cat["bayes_per_draw"],
                     cat["bayes_swapped_per_draw"])
    return {**records[0], **ratios, "draws": len(cat["returns_per_draw"]),
            "queries": float(cat["queries_per_draw"].mean()), "cpu_s": sum(r["cpu_s"] for r in records),
            "seeds": [r["seed"] for r in records]}


def _column(text: str) -> tuple[list[str], str]:
    """A table column: the row ids it reads and its heading. ``bandit:...,pool=N`` reads the
    row on draw seeds 0..N-1 (pooled into one cell); any other text is one row."""
    kind, _, rest = text.partition(":")
    items = [i for i in rest.split(",") if i]
    pool = [int(i.partition("=")[2]) for i in items if i.startswith("pool=")]
    kind, keys = parse_row(kind + ":" + ",".join(i for i in items if not i.startswith("pool=")))
    if not pool:
        return [row_id(kind, keys)], row_id(kind, keys).replace(",seed=0", "").replace(",draws=100", "")
    if kind != "bandit" or keys["seed"] != 0:
        raise SystemExit("planner_study: only bandit rows without a seed can pool draw seeds (pool=N reads "
                         "seeds 0..N-1)")
    ids = [row_id(kind, {**keys, "seed": k}) for k in range(pool[0])]
    heading = row_id(kind, {k: v for k, v in keys.items() if k != "seed"})
    return ids, heading.replace(f",draws={keys['draws']}", f",draws={keys['draws'] * pool[0]}")


def table_lines(rows: list[str] | None, cands: list[str] | None, *, cpu: bool = True) -> list[str]:
    """The Markdown table of the recorded rows (a column per row, a line per candidate). A
    bandit column written ``bandit:T=30,pool=2`` pools the records of draw seeds 0 and 1 (200
    draws); a candidate without all of them gets no cell there."""
    recs = [r for kind in ROW_KEYS for r in load(kind)]
    if rows:
        columns = [_column(r) for row in rows for r in ROW_SETS.get(row, [row])]
    else:
        columns = [_column(r) for r in dict.fromkeys(r["row"] for r in recs)]
    names = cands or list(dict.fromkeys(r["candidate"] for r in recs))
    by = {(r["candidate"], r["row"]): r for r in recs}

    def record(c: str, ids: list[str]) -> dict | None:
        got = [by.get((c, i)) for i in ids]
        if not all(got):
            return None
        return got[0] if len(got) == 1 else pooled_bandit(got)

    lines = ["| candidate | " + " | ".join(h for _, h in columns) + (" | CPU h |" if cpu else " |"),
             "|---" * (len(columns) + 1 + cpu) + "|"]
    for c in names:
        got = [record(c, ids) for ids, _ in columns]
        if not any(got):
            continue
        hours = sum(g["cpu_s"] for g in got if g) / 3600
        lines.append(f"| {c} | " + " | ".join(cell(g) for g in got) + (f" | {hours:.2f} |" if cpu else " |"))
    return lines


def total_cpu_hours() -> float:
    return sum(r["cpu_s"] for kind in ROW_KEYS for r in load(kind)) / 3600


def cmd_table(rows: list[str] | None, cands: list[str] | None):
    print("\n".join(table_lines(rows, cands)))
    print(f"\nCPU time of every recorded row: {total_cpu_hours():.2f} h")


def cmd_speed(old: str, new: str, sims: int, repeats: int):
    """Old and new defaults timed alternately in one process on ``arlkit bench``'s cases:
    CPU seconds per simulated transition of each, and the ratios."""
    from arlkit.bench import CASES, bench_agents

    pp_old, bp_old = CANDIDATES[old]
    pp_new, bp_new = CANDIDATES[new]
    specs = {"bamcp old": spec_with_sims(bp_old, "{sims}"), "bamcp new": spec_with_sims(bp_new, "{sims}"),
             "bamcp++ old": spec_with_sims(pp_old, "{sims}"), "bamcp++ new": spec_with_sims(pp_new, "{sims}")}
    print(f"old = {old}, new = {new}, {sims} simulations per search, {repeats} searches each, alternating; "
          f"ns per simulated transition (CPU time of the searching thread)")
    print("| task | BAMCP old | BAMCP new | BAMCP++ old | BAMCP++ new | BAMCP new/old | BAMCP++ new/old | "
          "BAMCP++/BAMCP old | new |")
    print("|---|---|---|---|---|---|---|---|---|")
    out = {}
    for label, env, episodes, steps in CASES:
        r = bench_agents(env, episodes, steps, specs, sims, repeats)
        ns = {k: 1e9 / v["cpu_transitions_per_s"] for k, v in r.items()}
        out[label] = {k: {**v, "ns_per_transition": ns[k]} for k, v in r.items()}
        print(f"| {label} | {ns['bamcp old']:.1f} | {ns['bamcp new']:.1f} | {ns['bamcp++ old']:.1f} | "
              f"{ns['bamcp++ new']:.1f} | {ns['bamcp new'] / ns['bamcp old']:.2f} | "
              f"{ns['bamcp++ new'] / ns['bamcp++ old']:.2f} | {ns['bamcp++ old'] / ns['bamcp old']:.2f} | "
              f"{ns['bamcp++ new'] / ns['bamcp new']:.2f} |", flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    with open(OUT / "speed.jsonl", "a") as f:
        f.write(json.dumps({"old": old, "new": new, "specs": specs, "sims": sims, "repeats": repeats,
                            "cases": out, "commit": _git_commit(), "load_average": os.getloadavg()[0],
                            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("candidate")
    r.add_argument("rows", nargs="+")
    t = sub.add_parser("table")
    t.add_argument("--rows", nargs="+", help="rows or row sets (a row's own keys are comma-separated)")
    t.add_argument("--candidates")
    sub.add_parser("list")
    sp = sub.add_parser("speed")
    sp.add_argument("--old", default="paper")
    sp.add_argument("--new", default="defaults")
    sp.add_argument("--sims", type=int, default=20000)
    sp.add_argument("--repeats", type=int, default=5)
    w = sub.add_parser("_row")
    w.add_argument("candidate")
    w.add_argument("row")
    a = ap.parse_args(argv)
    if a.cmd == "run":
        cmd_run(a.candidate, a.rows)
    elif a.cmd == "table":
        cmd_table(a.rows, a.candidates.split(",") if a.candidates else None)
    elif a.cmd == "speed":
        cmd_speed(a.old, a.new, a.sims, a.repeats)
    elif a.cmd == "list":
        for name, (pp, bp) in CANDIDATES.items():
            print(f"{name:14s} {pp}   |   {bp}")
        for name, rows in ROW_SETS.items():
            print(f"row set {name}: {' '.join(rows)}")
    else:
        kind, keys = parse_row(a.row)
        print(json.dumps(run_row(a.candidate, kind, keys)))


if __name__ == "__main__":
    main()
