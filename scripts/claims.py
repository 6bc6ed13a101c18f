"""The comparisons the docs state, recomputed from the committed records (issue 21, item 6).

Every sentence in README.md and docs/*.md that compares two numbers or says a target is met
should state the difference with its SE or a 95 % interval; this script prints those figures
from the records under docs/results/, and tests/test_docs.py checks the sentences against it.

    python scripts/claims.py

Paired differences are over the runs two agents share (the same seed and environment);
"within noise" means the 95 % interval (difference +- 1.96 SE) covers zero.
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
RESULTS = ROOT / "docs" / "results"
Z95 = 1.96

__all__ = ["against_paper", "bandit_lower_bounds", "early_coin_flip", "fig3_gaps", "fig5_gaps", "fresh_bandit",
           "gym_pair", "lines", "main", "paired", "paper_value", "planner_study", "study_pair", "table1_pair",
           "verdict"]


def _jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def paired(a: list[float], b: list[float]) -> tuple[float, float, int]:
    """Mean and SE of the run-by-run differences a - b (the lists are aligned by run)."""
    if len(a) != len(b) or len(a) < 2:
        raise ValueError(f"paired: need two aligned lists of at least 2 runs, got {len(a)} and {len(b)}")
    d = [x - y for x, y in zip(a, b)]
    return statistics.mean(d), statistics.stdev(d) / len(d) ** 0.5, len(d)


def verdict(diff: float, se: float) -> str:
    """'within noise' where the 95 % interval covers zero, else the distance in SEs."""
    return "within noise" if abs(diff) <= Z95 * se else f"{abs(diff) / se:.1f} SE"


def planner_study(kind: str, candidate: str, row: str) -> dict:
    """The one planner-study record of a candidate on a row."""
    found = [r for r in _jsonl(RESULTS / "planner-study" / f"{kind}.jsonl")
             if r["candidate"] == candidate and r["row"] == row]
    if len(found) != 1:
        raise LookupError(f"planner study: {len(found)} records for {candidate} on {row}")
    return found[0]


def study_pair(kind: str, row: str, new: str, old: str) -> tuple[float, float, int]:
    """Paired difference new - old of two planner-study candidates on one row (same seeds)."""
    a, b = planner_study(kind, new, row), planner_study(kind, old, row)
    key = "envs" if "envs" in a else None
    if key and a[key] != b[key]:
        raise ValueError(f"{row}: {new} and {old} ran on different MDPs")
    if a.get("seeds") is not None and b.get("seeds") is not None and a["seeds"] != b["seeds"]:
        raise ValueError(f"{row}: {new} and {old} ran on different seeds")
    return paired(a["returns"], b["returns"])


def bandit_lower_bounds(candidate: str = "ud-est") -> dict[int, tuple[float, float, float]]:
    """Per horizon: the variance-reduced ratio to the Bayes-optimal return over the pooled draw
    sets 0 and 1 (200 draws), its SE and the lower end of its 95 % interval, in %. These are
    the draws the study chose the candidate on, so the bounds are optimistic."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import planner_study as ps  # the study's own pooling, so the figures are the table's

    out = {}
    for T in (5, 10, 15, 20, 30, 40, 50):
        recs = [planner_study("bandit", candidate, f"bandit:T={T},sims=200000,draws=100,seed={s}") for s in (0, 1)]
        pooled = ps.pooled_bandit(recs)
        ratio, se = 100 * pooled["vr_ratio"], 100 * pooled["vr_ratio_se"]
        out[T] = (ratio, se, ratio - Z95 * se)
    return out


def fresh_bandit(candidate: str = "ud-est", seed: int = 3) -> dict[int, tuple[float, float, float]]:
    """Like :func:`bandit_lower_bounds`, on a draw set that chose nothing (seed 3), for the
    horizons that have been run on it."""
    out = {}
    for T in (5, 10, 15, 20, 30, 40, 50):
        try:
            rec = planner_study("bandit", candidate, f"bandit:T={T},sims=200000,draws=100,seed={seed}")
        except LookupError:
            continue
        ratio, se = 100 * rec["vr_ratio"], 100 * rec["vr_ratio_se"]
        out[T] = (ratio, se, ratio - Z95 * se)
    return out


def table1_pair(folder: str, group: str, new: str, old: str) -> tuple[float, float, int]:
    """Paired difference new - old of two Table 1 columns on one row, over the runs both have
    (same grid point and repeat, hence the same seed and MDP)."""
    by: dict[str, dict[tuple, float]] = {new: {}, old: {}}
    for r in _jsonl(RESULTS / folder / "runs.jsonl"):
        if r["group"] == group and r["agent"] in by:
            by[r["agent"]][json.dumps(r["point"], sort_keys=True), r["rep"]] = r["return"]
    shared = sorted(set(by[new]) & set(by[old]))
    return paired([by[new][k] for k in shared], [by[old][k] for k in shared])


def paper_value(group: str, agent: str = "BAMCP++") -> float:
    """The paper's Table 1 mean for a row, as the table1 spec records it."""
    import tomllib

    spec = tomllib.loads((ROOT / "arlkit" / "experiments" / "specs" / "table1.toml").read_text())
    cell = next(g["paper"][agent] for g in spec["groups"] if g["name"] == group)
    return float(cell.split("[")[0])


def against_paper(folder: str, group: str, agent: str = "BAMCP++") -> tuple[float, float, int, float]:
    """Our mean on a Table 1 row, its SE, the run count and the paper's mean (the paper gives no
    run count, so only our SE enters the interval)."""
    xs = _runs_by(RESULTS / folder / "runs.jsonl", group, agent)
    return statistics.mean(xs), statistics.stdev(xs) / len(xs) ** 0.5, len(xs), paper_value(group)


def gym_pair(group: str, new: str, old: str = "Random") -> tuple[float, float, int]:
    """Paired difference new - old on one task of ``docs/results/gym`` (same repeat, same seed)."""
    by: dict[str, dict[int, float]] = {new: {}, old: {}}
    for r in _jsonl(RESULTS / "gym" / "runs.jsonl"):
        if r["group"] == group and r["agent"] in by:
            by[r["agent"]][r["rep"]] = r["return"]
    shared = sorted(set(by[new]) & set(by[old]))
    return paired([by[new][k] for k in shared], [by[old][k] for k in shared])


def fig5_gaps(folder: str = "fig5-paper") -> dict[str, tuple[float, float, int]]:
    """Figure 5: per planner, the best root Q(query) minus the best Q(no query) after the last
    chunk of simulations, paired within each run, its SE and the run count."""
    from paper_tables import best_q

    by: dict[str, list[float]] = {}
    for r in _jsonl(RESULTS / folder / "runs.jsonl"):
        last = r["trace"][-1]
        q0, q1 = (best_q(last["root_q"], last["root_visits"], i) for i in (0, 1))
        by.setdefault(r["agent"], []).append(q1 - q0)
    return {a: (statistics.mean(g), statistics.stdev(g) / len(g) ** 0.5, len(g)) for a, g in by.items()}


def _runs_by(path: Path, group: str, agent: str) -> list[float]:
    return [r["return"] for r in _jsonl(path) if r["group"] == group and r["agent"] == agent]


def early_coin_flip() -> dict[str, tuple[float, float, int, float]]:
    """Table 1 (paper budget, scaled Early Fork): BAMCP++'s mean, its SE and run count per Early
    row, and the coin flip's expected return on that row (docs/foundation.md)."""
    flip = {"Early4-30": 24.4, "Early5-30": 24.0, "Early4-50": 40.6, "Early5-50": 40.0}
    out = {}
    for group, expected in flip.items():
        xs = _runs_by(RESULTS / "table1-paper" / "runs.jsonl", group, "BAMCP++")
        out[group] = (statistics.mean(xs), statistics.stdev(xs) / len(xs) ** 0.5, len(xs), expected)
    return out


def fig3_gaps(folder: str = "fig3-paper") -> dict[int, dict[str, tuple[float, float]]]:
    """Figure 3 at the paper's budget: per horizon, BAMCP++'s mean minus random's and minus
    optimal-3q's, each with the SE of the difference (independent runs, so the SEs add in
    quadrature)."""
    by: dict[tuple[int, str], list[float]] = {}
    for r in _jsonl(RESULTS / folder / "runs.jsonl"):
        by.setdefault((r["point"]["episodes"], r["agent"]), []).append(r["return"])
    agents = {a for _, a in by}
    plus = next(a for a in agents if a == "BAMCP++")
    out = {}
    for T in sorted({t for t, _ in by}):
        row = {}
        m, s = statistics.mean(by[T, plus]), statistics.stdev(by[T, plus]) ** 2 / len(by[T, plus])
        for other in agents - {plus}:
            xs = by.get((T, other))
            if xs and len(xs) > 1:
                row[other] = (m - statistics.mean(xs), (s + statistics.stdev(xs) ** 2 / len(xs)) ** 0.5)
        out[T] = row
    return out


def _f(diff: float, se: float, digits: int = 2) -> str:
    return f"{diff:+.{digits}f} (SE {se:.{digits}f})"


def lines() -> list[str]:
    out = ["Bandit, ud-est (bamcp++'s defaults), 200 draws (seeds 0, 1: the draws that chose it):"]
    for T, (ratio, se, low) in bandit_lower_bounds().items():
        out.append(f"  T = {T}: {ratio:.1f} % [SE {se:.1f}], 95 % lower bound {low:.1f} %")
    for label, kind, row, new, old in [
        ("Rand-25 at 5,000 simulations, ud-est - paper", "rand-25", "rand-25:sims=5000", "ud-est", "paper"),
        ("Rand-25 at 5,000 simulations, est - paper", "rand-25", "rand-25:sims=5000", "est", "paper"),
        ("Rand-25 at 5,000 simulations, mm0.5 - paper", "rand-25", "rand-25:sims=5000", "mm0.5", "paper"),
        ("Late Fork at 200,000 simulations, ud-est - paper", "late-fork", "late-fork:sims=200000,seeds=10", "ud-est", "paper"),
        ("Late Fork at 200,000 simulations, est - paper", "late-fork", "late-fork:sims=200000,seeds=10", "est", "paper"),
        ("Late Fork at 20,000 simulations, mm0.5 - paper", "late-fork", "late-fork:sims=20000,seeds=10", "mm0.5", "paper"),
        ("Double-Loop (4 seeds), mm0.5 - paper", "double-loop", "double-loop:sims=10000,seeds=4", "mm0.5", "paper"),
        ("Double-Loop (4 seeds), ud-est - paper", "double-loop", "double-loop:sims=10000,seeds=4", "ud-est", "paper"),
    ]:
        d, se, n = study_pair(kind, row, new, old)
        out.append(f"{label}: {_f(d, se)} over {n} paired runs, 95 % interval "
                   f"[{d - Z95 * se:.2f}, {d + Z95 * se:.2f}]: {verdict(d, se)}")
    fresh = fresh_bandit()
    if fresh:
        out.append("Bandit, ud-est, 100 fresh draws (seed 3, used to choose nothing):")
        for T, (ratio, se, low) in fresh.items():
            out.append(f"  T = {T}: {ratio:.1f} % [SE {se:.1f}], 95 % lower bound {low:.1f} %")
    for folder, group, new, old in [("table1", "Rand-25", "BAMCP++ defaults", "BAMCP++"),
                                    ("table1-paper", "Rand-25", "BAMCP++ defaults", "BAMCP++"),
                                    ("table1-paper", "Rand-25", "MCCH", "First-N")]:
        d, se, n = table1_pair(folder, group, new, old)
        out.append(f"Table 1 ({folder}) {group}, {new} - {old}: {_f(d, se, 1)} over {n} paired runs: {verdict(d, se)}")
    for folder, group in [("table1-paper", g) for g in ("Late4-30", "Late5-30", "Late4-50", "Late5-50")] + [
            ("table1", "Early5-50")]:
        m, se, n, paper = against_paper(folder, group)
        out.append(f"Table 1 ({folder}) {group}, BAMCP++ {m:.1f} (SE {se:.1f}, {n} runs) - paper {paper:.1f} = "
                   f"{m - paper:+.1f}: {verdict(m - paper, se)}")
    for agent in ("BAMCP++, sparse prior", "BAMCP++", "First-N", "MCCH"):
        d, se, n = gym_pair("Taxi", agent)
        out.append(f"Taxi, {agent} - Random: {_f(d, se, 0)} over {n} paired runs: {verdict(d, se)}")
    out.append("Table 1 (paper budget, scaled Early Fork), BAMCP++ against the coin flip's expectation:")
    for group, (m, se, n, flip) in early_coin_flip().items():
        out.append(f"  {group}: {m:.1f} (SE {se:.1f}, {n} runs) - {flip:.1f} = {m - flip:+.1f}: {verdict(m - flip, se)}")
    out.append("Figure 3 at the paper's budget, BAMCP++ (u = 20) minus the others (SE of the difference):")
    for T, row in fig3_gaps().items():
        out.append(f"  T = {T}: " + "; ".join(f"- {a} {_f(d, se, 1)}" for a, (d, se) in sorted(row.items())))
    rootq = planner_study("rootq", "paper", "rootq:T=15,sims=200000,runs=20")
    u20 = planner_study("rootq", "paper-u20", "rootq:T=15,sims=200000,runs=20")
    out.append(f"Figure 5 (T = 15, 200,000 simulations, root Q(query) - Q(no query)): u = 20 "
               f"{_f(u20['gap'], u20['gap_se'], 3)}, queries first in {round(u20['query_first'] * u20['runs'])} of {u20['runs']}; "
               f"u = 3 {_f(rootq['gap'], rootq['gap_se'], 3)}, queries first in "
               f"{round(rootq['query_first'] * rootq['runs'])} of {rootq['runs']}; exact +{rootq['q_star_query'] - rootq['q_star_no_query']:.3f}")
    for folder in ("fig5", "fig5-paper"):
        for agent, (d, se, n) in sorted(fig5_gaps(folder).items()):
            out.append(f"Figure 5 ({folder}, u = 20), {agent}: Q(query) - Q(no query) {_f(d, se, 3)} over {n} runs: "
                       f"{verdict(d, se)}")
    return out


def main(argv: list[str] | None = None) -> int:
    print("\n".join(lines()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
