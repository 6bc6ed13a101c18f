#!/usr/bin/env python3
"""The docs' result tables, computed from the committed results so they cannot go stale.

    python scripts/paper_tables.py            # print the blocks
    python scripts/paper_tables.py --write    # put them into the docs between their markers
    python scripts/paper_tables.py --check    # exit 1 with a diff if a block in the docs is stale

Each block sits between its marker pair in one of README.md and docs/*.md (whichever file
holds it: a block may move between pages without changing this script; a pair found in no
file, or in two, is an error). Several blocks. ``<!-- planner-study:start -->`` ... ``<!-- planner-study:end -->`` holds the
planner study's tables (``benchmarks/planner_study.py table`` over
``docs/results/planner-study/*.jsonl``). The block between ``<!-- paper-tables:start -->``
and ``<!-- paper-tables:end -->`` is made from ``docs/results/{table1,fig3,fig4,fig5}-paper/`` (runs.jsonl and experiment.json), the
files ``arlkit reproduce NAME --budget paper`` wrote (copied there as they grew). Each table
says how many runs it averages; a Table 1 cell with fewer runs than planned says so, and a
cell below the issue's target (BAMCP++: the paper's mean minus half its SD; MCCH, First-N: the
paper's mean minus its SD) is marked. ``<!-- table1-small:start -->``, ``fig3-small`` and
``fig4-small`` hold those tables at the small budget, from ``docs/results/{table1,fig3,fig4}/``
(no target marks: the targets are the paper budget's). ``<!-- table1-summary:start -->`` (the
README) is Table 1 at the paper's budget at a glance: the mean returns, ours beside the paper's;
``<!-- results-index:start -->`` (docs/results/index.md) lists every results folder.
``tests/test_docs.py`` runs ``--check``.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

from arlkit.experiments.jsonl import read_records
from arlkit.experiments.reports.common import fmt_mean_sd, parse_paper_value, stats
from arlkit.experiments.reports.q_vs_sims import best_q

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
#: The Markdown files that may hold a block.
DOC_FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), RESULTS / "index.md"]


def _markers(name: str) -> tuple[str, str]:
    """The start and end markers of the block ``name``."""
    return f"<!-- {name}:start -->", f"<!-- {name}:end -->"


START, END = _markers("paper-tables")
STUDY_START, STUDY_END = _markers("planner-study")
#: The README's Table 1 at a glance and the small-budget tables: (marker name, its lines).
SMALL_BLOCKS = [("results-index", lambda: results_index()), ("table1-summary", lambda: table1_summary()), ("table1-small", lambda: table1("table1", targets=False)),
                ("fig3-small", lambda: fig3("fig3")), ("fig4-small", lambda: fig4("fig4"))]
#: The planner study's tables (docs/quality.md): (title, rows, candidates; None = every recorded one).
STUDY_TABLES = [
    ("Screening at 20,000 simulations: percent of the Bayes-optimal return on 100 prior draws, paired SE in "
     "brackets, then the variance-reduced ratio [SE], then queries a run (the Bayes policy's: 0.0, 1.0, 2.4, 3.0 "
     "at T = 5, 15, 30, 50)", ["screen"], None),
    ("Root Q at the first step against the exact Q*: Q(query) - Q*(query) / Q(no query) - Q*(no query), and "
     "(the estimated gap Q(query) - Q(no query); the exact gap is +0.125 at T = 15, +0.156 at T = 30), mean of "
     "20 runs", ["rootq"], None),
    ("At 200,000 simulations and on the other tasks: the paper's parts (`paper`, the defaults until this "
     "study) beside the best scale-free rule, the power-mean backup, `est` and `ud-est` (`u_scale=depth,"
     "learn_from=estimates`: `bamcp++`'s defaults now) (the issue's targets: >= 97 % at every T; Late Fork "
     ">= 27.5 at 200,000 simulations; Rand-25 at 5,000 simulations not below 62.0; Double-Loop >= 384)",
     ["bandit200k", "others", "late-fork:sims=20000"], ["paper", "mm0.5", "mm0.5-p4-10", "est", "ud-est"]),
    ("At 200,000 simulations on 200 prior draws a horizon (the draw seeds 0 and 1 pooled), beside the exact "
     "Bayes-optimal policy run through the same harness: its ratio is 100 % in expectation, so its spread is "
     "the harness's noise floor; `est` where it has both draw sets", ["bandit200k-pooled"],
     ["bayes-optimal", "paper", "est", "ud-est"]),
    ("T = 15 on 300 draws: a third draw set (seed 2) run for the candidates that disagree there",
     ["bandit:T=15,pool=3"], ["bayes-optimal", "paper", "est", "ud-est"]),
    ("Why `est` lost at T = 15 (the third draw set, 200,000 simulations): learning faster (`rollout_lr=1`) or a "
     "colder rollout (`temperature=0.05`) does not mend it; scaling UCB's constant by the depth left does",
     ["bandit:T=15,seed=2"], ["paper", "est", "est-lr1", "est-t05", "est-lr1-t05", "ud", "ud-est"]),
    ("Fresh draws (seed 3, 100 draws, 200,000 simulations), which chose nothing: `bamcp++`'s defaults "
     "(`ud-est`) where they have been run (issue 21, item 6)",
     ["bandit:T=5,seed=3", "bandit:T=10,seed=3", "bandit:T=15,seed=3"], ["ud-est"]),
]


def _records(name: str) -> list[dict]:
    """The records of ``docs/results/<name>/runs.jsonl`` as the reports read them
    (the first record of each key)."""
    path = RESULTS / name / "runs.jsonl"
    return list(read_records(path).records.values()) if path.is_file() else []


def _experiment(name: str) -> dict:
    path = RESULTS / name / "experiment.json"
    return json.loads(path.read_text()) if path.is_file() else {}


def _core_time(records) -> str:
    """The run times of ``records`` summed, in the unit that reads best."""
    seconds = sum(float(r.get("wall_s") or 0.0) for r in records)
    if seconds >= 3600:
        return f"{seconds / 3600:.1f} core-hours"
    if seconds >= 60:
        return f"{seconds / 60:.0f} core-minutes"
    return f"{seconds:.0f} core-seconds" if seconds >= 1 else "under a core-second"


def table1(name: str = "table1-paper", targets: bool = True) -> list[str]:
    """Table 1 from ``docs/results/<name>/``; ``targets`` marks the cells below the issue's
    targets (set for the paper's budget, which they are stated for)."""
    recs = _records(name)
    exp = _experiment(name)
    if not recs or not exp:
        return [f"(Table 1 has not been run into docs/results/{name}.)"]
    groups = exp["experiment"]["groups"]
    # (columns of ours, the paper's column after them): the defaults column is set beside the
    # paper's BAMCP++ and held to its target
    blocks = [(["BAMCP++", "BAMCP++ defaults"], "BAMCP++"), (["MCCH"], "MCCH"), (["First-N"], "First-N")]
    agents = [a for ours, _ in blocks for a in ours]
    by = defaultdict(list)
    for r in recs:
        by[(r["group"], r["agent"])].append(float(r["return"]))
    core = {a: _core_time([r for r in recs if r["agent"] == a]) for a in agents}
    header = []
    for ours, paper_agent in blocks:
        header += [f"{a} (ours)" if a == paper_agent else a for a in ours] + [f"{paper_agent} (paper)"]
    lines = ["| task | " + " | ".join(header) + " |", "|---|" + "---|" * len(header)]
    below = []
    for g in groups:
        name = g["name"]
        cells = [name]
        for ours, paper_agent in blocks:
            paper = g.get("paper", {}).get(paper_agent, "")
            pv = parse_paper_value(paper)
            target = pv[0] - (0.5 if paper_agent == "BAMCP++" else 1.0) * pv[1] if pv else None
            for a in ours:
                vals = by.get((name, a), [])
                if not vals:
                    cells.append("not run yet")
                    continue
                st = stats(vals)
                text = f"{fmt_mean_sd(st['mean'], st['sd'])} (n={st['n']})"
                if targets and target is not None and st["mean"] < target:
                    # the mean's SE only: the paper gives no run count, so its own SE is unknown
                    se = st["sd"] / math.sqrt(st["n"]) if st["n"] > 1 else math.inf
                    gap = target - st["mean"]
                    text += " **below target**" + (" (within noise)" if gap <= 1.96 * se else f" ({gap / se:.1f} SE)")
                    below.append(f"{a} on {name}")
                cells.append(text)
            cells.append(paper)
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    specs = defaultdict(lambda: defaultdict(list))  # agent -> spec -> rows
    for g in groups:
        for r in recs:
            if r["group"] == g["name"] and g["name"] not in specs[r["agent"]][r["agent_spec"]]:
                specs[r["agent"]][r["agent_spec"]].append(g["name"])
    described = []
    for a in agents:
        if len(specs[a]) == 1:
            described.append(f"{a} `{next(iter(specs[a]))}`")
        elif specs[a]:
            described.append(f"{a} " + ", ".join(f"`{s}` ({', '.join(rows)})" for s, rows in specs[a].items()))
    lines.append("Agents: " + "; ".join(described) + ". Core time: "
                 + ", ".join(f"{a} {core[a]}" for a in agents if specs[a]) + ".")
    if targets:
        lines.append("Targets (the issue): BAMCP++ (both columns) at least the paper's mean minus half its SD, "
                     "MCCH and First-N at least the paper's mean minus its SD; "
                     + ("cells below are marked, with the shortfall in SEs of our mean, or \"within noise\" where "
                        "the mean's 95 % interval reaches the target." if below else "no cell is below its target."))
    else:
        lines.append(f"{len(recs)} runs ({exp['experiment'].get('name', 'table1')}, budget "
                     f"`{exp.get('budget')}`, {exp['vars']['sims']:,} simulations per step): `{exp['command']}`.")
    return lines


def table1_summary(name: str = "table1-paper") -> list[str]:
    """Table 1 at a glance (the README): each row's mean return, ours against the paper's."""
    recs = _records(name)
    exp = _experiment(name)
    if not recs or not exp:
        return [f"(Table 1 has not been run into docs/results/{name}.)"]
    by = defaultdict(list)
    for r in recs:
        by[(r["group"], r["agent"])].append(float(r["return"]))
    columns = [("BAMCP++", "BAMCP++"), ("BAMCP++ defaults", None), ("MCCH", "MCCH"), ("First-N", "First-N")]
    header = [f"{a} (ours / paper)" if paper else f"{a} (ours)" for a, paper in columns]
    lines = ["| task | " + " | ".join(header) + " |", "|---|" + "---|" * len(columns)]
    for g in exp["experiment"]["groups"]:
        cells = [g["name"]]
        for agent, paper_agent in columns:
            vals = by.get((g["name"], agent), [])
            ours = f"{stats(vals)['mean']:.1f}" if vals else "not run yet"
            pv = parse_paper_value(g.get("paper", {}).get(paper_agent, "")) if paper_agent else None
            cells.append(f"{ours} / {pv[0]:.1f}" if pv else ours)
        lines.append("| " + " | ".join(cells) + " |")
    sims = exp.get("vars", {}).get("sims")
    lines += ["", f"Mean return over {len(recs)} runs at {sims:,} simulations per step (the paper's budget); "
              "the run counts, SDs and the agents' specs are in the full table."]
    return lines


def results_index() -> list[str]:
    """One row per folder of docs/results/ that holds a report: its title (the report's first
    heading), its records and the command that wrote them."""
    lines = ["| folder | what | runs | command |", "|---|---|---|---|"]
    for report in sorted(RESULTS.glob("**/report.md")):
        folder = report.parent.relative_to(RESULTS).as_posix()
        title = next((ln.lstrip("# ").strip() for ln in report.read_text().splitlines() if ln.startswith("# ")), "")
        runs = len(_records(folder)) if (report.parent / "runs.jsonl").is_file() else ""
        command = _experiment(folder).get("command", "")
        lines.append(f"| [{folder}]({folder}/report.md) | {title} | {runs} | {f'`{command}`' if command else ''} |")
    return lines


def _sims(name: str) -> str:
    sims = _experiment(name).get("vars", {}).get("sims")
    return f"{sims:,}" if isinstance(sims, int) else "?"


def fig3(name: str = "fig3-paper") -> list[str]:
    recs = _records(name)
    if not recs:
        return [f"(Figure 3 has not been run into docs/results/{name}.)"]
    by = defaultdict(list)
    for r in recs:
        by[(int(r["episodes"]), r["agent"])].append(float(r["return"]))
    agents = [a for a in ("BAMCP", "BAMCP++", "BAMCP++ defaults", "Bayes-optimal", "random", "optimal-3q")
              if any(k[1] == a for k in by)]
    horizons = sorted({k[0] for k in by})
    lines = ["| T | " + " | ".join(agents) + " | 0.8T - 1.5 |", "|---|" + "---|" * (len(agents) + 1)]
    for T in horizons:
        cells = [str(T)]
        for a in agents:
            v = by.get((T, a), [])
            if not v:
                cells.append("")
                continue
            st = stats(v)
            cells.append(f"{st['mean']:.1f} ± {st['se']:.1f}")
        cells.append(f"{0.8 * T - 1.5:.1f}")
        lines.append("| " + " | ".join(cells) + " |")
    n = sorted({len(v) for v in by.values()})
    lines += ["", f"Mean ± SE over {n[0] if len(n) == 1 else f'{n[0]}-{n[-1]}'} runs per point "
              f"({_sims(name)} simulations per step); {len(recs)} runs, {_core_time(recs)}."]
    return lines


def fig4(name: str = "fig4-paper") -> list[str]:
    recs = _records(name)
    if not recs:
        return [f"(Figure 4 has not been run into docs/results/{name}.)"]
    by = defaultdict(list)
    for r in recs:
        q = r["queried"]
        by[(int(r["episodes"]), r["agent"])].append(json.loads(q) if isinstance(q, str) else q)
    agents = [a for a in ("BAMCP", "BAMCP++", "Bayes-optimal") if any(k[1] == a for k in by)]
    shown = 6
    lines = ["| T, agent | " + " | ".join(f"t={t + 1}" for t in range(shown)) + " | queries a run | runs |",
             "|---|" + "---|" * (shown + 2)]
    for T in sorted({k[0] for k in by}):
        for a in agents:
            runs = by.get((T, a), [])
            if not runs:
                continue
            probs = [sum(q[t] for q in runs) / len(runs) for t in range(shown)]
            per_run = sum(sum(q) for q in runs) / len(runs)
            lines.append(f"| {T}, {a} | " + " | ".join(f"{p:.2f}" for p in probs)
                         + f" | {per_run:.2f} | {len(runs)} |")
    lines += ["", f"Probability of querying at trial t ({_sims(name)} simulations per step); {len(recs)} runs, "
              f"{_core_time(recs)}."]
    return lines


def fig5() -> list[str]:
    recs = _records("fig5-paper")
    if not recs:
        return ["(Figure 5 at the paper's budget has not been run.)"]
    best = defaultdict(lambda: defaultdict(list))
    for r in recs:
        last = r["trace"][-1]
        for i in (0, 1):
            q = best_q(last["root_q"], last["root_visits"], i)
            if math.isfinite(q):
                best[r["agent"]][i].append(q)
    lines = ["| agent | Q(no query) | Q(query) | runs |", "|---|---|---|---|"]
    sims = recs[0]["trace"][-1]["sims"]
    for a in sorted(best):
        q0, q1 = best[a][0], best[a][1]
        lines.append(f"| {a} | {sum(q0) / len(q0):.3f} | {sum(q1) / len(q1):.3f} | {len(q0)} |")
    lines += ["", f"Root Q at the first trial, T = 15, after {sims:,} simulations (mean over runs, best action "
              f"of each kind); {len(recs)} runs, {_core_time(recs)}."]
    return lines


def _study():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import planner_study

    return planner_study


def study_block() -> str:
    study = _study()
    parts = [STUDY_START, ""]
    for title, rows, cands in STUDY_TABLES:
        parts += [f"*{title}*", "", *study.table_lines(rows, cands, cpu=False), ""]
    parts += [f"CPU time of every recorded row of the study: {study.total_cpu_hours():.2f} core-hours.", "",
              STUDY_END]
    return "\n".join(parts)


def block() -> str:
    parts = [START, "", "### Table 1 at the paper's budget", "", *table1(), "",
             "### Figure 3 at the paper's budget", "", *fig3(), "",
             "### Figure 4 at the paper's budget", "", *fig4(), "",
             "### Figure 5 at the paper's budget", "", *fig5(), "", END]
    return "\n".join(parts)


def _replace(text: str, start: str, end: str, want: str) -> tuple[str, str]:
    """(``text`` with the block between ``start`` and ``end`` replaced by ``want``, the old block)."""
    head, rest = text.split(start, 1)
    old, tail = rest.split(end, 1)
    return head + want + tail, start + old + end


def _holder(texts: dict[Path, str], start: str, end: str) -> Path:
    """The one file of ``texts`` that holds the marker pair ``start`` ... ``end``."""
    holders = [p for p, t in texts.items() if start in t and end in t]
    if len(holders) != 1:
        where = ", ".join(str(p.relative_to(ROOT)) for p in holders) or "none of README.md, docs/*.md"
        raise SystemExit(f"paper_tables: the block {start} ... {end} must be in exactly one file; found in {where}")
    return holders[0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args(argv)
    blocks = [(START, END, block()), (STUDY_START, STUDY_END, study_block())]
    for name, lines in SMALL_BLOCKS:
        start, end = _markers(name)
        blocks.append((start, end, "\n".join([start, "", *lines(), "", end])))
    if not (a.write or a.check):
        print("\n\n".join(b for _, _, b in blocks))
        return 0
    texts = {p: p.read_text() for p in DOC_FILES}
    changed: set[Path] = set()
    stale = False
    for start, end, want in blocks:
        path = _holder(texts, start, end)
        texts[path], have = _replace(texts[path], start, end, want)
        if have != want:
            changed.add(path)
            if a.check:
                stale = True
                name = path.relative_to(ROOT)
                sys.stdout.writelines(difflib.unified_diff(have.splitlines(True), want.splitlines(True),
                                                           f"{name} (committed)", "from docs/results"))
    if a.check:
        if stale:
            print("\npaper_tables: a results block of the docs is stale; run python scripts/paper_tables.py --write")
        return 1 if stale else 0
    for path in changed:
        path.write_text(texts[path])
    return 0


if __name__ == "__main__":
    sys.exit(main())
