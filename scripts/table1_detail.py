#!/usr/bin/env python3
"""A Table 1 results folder with the detail issue 21 asks for, computed from its records.

    python scripts/table1_detail.py table1-v2-small       # docs/results/table1-v2-small

Prints which reading of the Forks' transitions the folder ran, the table as
``scripts/paper_tables.py`` makes it (every cell with its run count, cells below the issue's
targets marked), then per row: each column's queries a run, the paired difference of the two
BAMCP++ columns (they share seeds, rep by rep) with its SE, and on the Early rows of the
paper's build how many runs queried and spent at least 80 % of their episodes on chain A
(``benchmarks/early_fork_chain.py``).
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from paper_tables import _experiment, _records, stats, table1  # noqa: E402


def table1_detail(name: str) -> list[str]:
    """Per Fork row of ``docs/results/<name>/``: each column's queries a run, the paired
    difference of the two BAMCP++ columns (same seeds, rep by rep) with its SE, and on the
    Early rows (``rewards=paper``) how many runs queried and took chain A."""
    recs = _records(name)
    if not recs:
        return [f"(Table 1 has not been run into docs/results/{name}.)"]
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from early_fork_chain import took_chain_a

    by = defaultdict(dict)
    for r in recs:
        by[(r["group"], r["agent"])][r["rep"]] = r
    agents = ["BAMCP++", "BAMCP++ defaults", "MCCH", "First-N"]
    lines = ["| task | " + " | ".join(f"{a}: queries a run" for a in agents)
             + " | defaults minus BAMCP++ (paired) | queried and spent >= 80 % of episodes on chain A (BAMCP++ / defaults) |",
             "|---|" + "---|" * (len(agents) + 2)]
    for group in dict.fromkeys(r["group"] for r in recs):
        cells = [group]
        for a in agents:
            runs = list(by.get((group, a), {}).values())
            cells.append(f"{sum(r['queries'] for r in runs) / len(runs):.1f} (n={len(runs)})" if runs else "")
        ours, dflt = by.get((group, "BAMCP++"), {}), by.get((group, "BAMCP++ defaults"), {})
        reps = sorted(set(ours) & set(dflt))
        if len(reps) >= 2:
            d = [dflt[k]["return"] - ours[k]["return"] for k in reps]
            st = stats(d)
            cells.append(f"{st['mean']:+.2f} [SE {st['se']:.2f}] (n={st['n']})")
        else:
            cells.append("")
        env = next(iter(ours.values()), {}).get("config", {}).get("env", {})
        if env.get("name") == "early-fork" and env.get("rewards") == "paper" and not env.get("chain_b"):
            counts = []
            for runs in (ours, dflt):
                ok = sum(took_chain_a(r["queries"], r["earned"], r["episodes"]) for r in runs.values())
                counts.append(f"{ok}/{len(runs)}")
            cells.append(" / ".join(counts))
        else:
            cells.append("")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python scripts/table1_detail.py NAME  (a folder of docs/results)", file=sys.stderr)
        return 2
    name = argv[0]
    if not (ROOT / "docs" / "results" / name / "runs.jsonl").is_file():
        print(f"table1_detail: error: docs/results/{name}/runs.jsonl does not exist", file=sys.stderr)
        return 2
    exp = _experiment(name)
    label = (f"docs/results/{name}: budget `{exp.get('budget')}`, the Forks' transitions "
             f"`{exp.get('vars', {}).get('transitions', 'unknown (before issue 21)')}`")
    print("\n".join([label, ""] + table1(name, targets=True) + [""] + table1_detail(name)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
