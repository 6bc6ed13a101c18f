#!/usr/bin/env python3
"""Where Early Fork pays, and who takes chain A: the same prior, three placements of the pay.

    python scripts/early_fork_placement.py run --sims 20000 --seeds 20       # append runs (resumable)
    python scripts/early_fork_placement.py table                             # the table, from the records

``early-fork:n=4,episodes=30`` (known transitions, ``chain_b=0``) with its one paying step at
chain A's ``last`` state (the default build), its ``first`` state or the ``fork`` action
(``pays=``): the agent's prior (Beta(0.5, 0.5) on every pair) is the same for all three, so
they are equally likely under it, and a planner's Bayes value cannot prefer one. Each run
records its return, queries and the chain of every episode; it "queried and took chain A"
when it queried and every episode of its second half is on chain A (issue 21's done-when,
``benchmarks/early_fork_chain.py``). Records: ``docs/results/early-fork-placement/runs.jsonl``
(one line a run; a run already recorded is not run again).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECORDS = ROOT / "docs" / "results" / "early-fork-placement" / "runs.jsonl"
PLACEMENTS = ("last", "first", "fork")
ENV = "early-fork:n=4,episodes=30"
EPISODES = 30
#: Table 1's agents for Early4-30 (docs/results/table1-v2-paper/tuned-used.json: MCCH's mu).
AGENTS = {"bamcp++-paper": "bamcp++-paper:sims={sims}", "bamcp++": "bamcp++:sims={sims}",
          "mcch": "mcch:mu=200.0,epsilon=0.1", "first-n": "first-n:n=1,epsilon=0.1"}


def _load(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _chains(res, start_state: int) -> str:
    """The chain of every episode (``A``/``B``), lower case where the episode queried."""
    import numpy as np

    at_fork = np.flatnonzero(res.states == start_state)
    ends = list(at_fork[1:]) + [len(res.states)]
    return "".join(("a" if res.actions[t] == 0 else "b") if res.queried[t:e].any() else
                   ("A" if res.actions[t] == 0 else "B") for t, e in zip(at_fork, ends))


def took_chain_a(queries: int, chains: str) -> bool:
    return queries >= 1 and set(chains[len(chains) // 2:].upper()) == {"A"}


def run_all(sims: int, seeds: int, agents: list[str], placements: list[str], path: Path) -> int:
    from arlkit import make_agent_config, make_problem, run

    done = {(r["pays"], r["agent"], r["sims"], r["seed"]) for r in _load(path)}
    path.parent.mkdir(parents=True, exist_ok=True)
    for pays in placements:
        problem = make_problem(f"{ENV},pays={pays}")
        for name in agents:
            spec = AGENTS[name].format(sims=sims)
            used_sims = sims if "{sims}" in AGENTS[name] else 0
            config = make_agent_config(spec)
            for seed in range(seeds):
                if (pays, name, used_sims, seed) in done:
                    continue
                res = run(problem, config, seed=seed)
                chains = _chains(res, problem.start_state)
                row = {"pays": pays, "agent": name, "spec": spec, "sims": used_sims, "seed": seed,
                       "return": float(res.total_return), "queries": int(res.queries), "chains": chains,
                       "took_a": took_chain_a(int(res.queries), chains)}
                with path.open("a") as f:  # one line a run: an interrupted study keeps every finished run
                    f.write(json.dumps(row) + "\n")
                print(f"{pays:5s} {spec:28s} seed {seed:2d}  return {row['return']:6.1f}  queries "
                      f"{row['queries']:3d}  {chains}", flush=True)
    return 0


def _mean_sd(xs):
    m = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else 0.0
    return m, sd


def table(path: Path) -> str:
    rows = _load(path)
    cells: dict = {}
    for r in rows:
        cells.setdefault((r["agent"], r["sims"]), {}).setdefault(r["pays"], []).append(r)
    lines = [f"{ENV} (known transitions), mean [SD] return over seeds; the runs that queried and took chain A; "
             "queries a run",
             "",
             "| agent | " + " | ".join(f"pays={p}" for p in PLACEMENTS) + " |",
             "|---|" + "---|" * len(PLACEMENTS)]
    order = list(AGENTS)
    for (agent, sims), by in sorted(cells.items(), key=lambda kv: (order.index(kv[0][0]), kv[0][1])):
        spec = next(iter(by.values()))[0]["spec"]
        out = []
        for p in PLACEMENTS:
            runs = sorted(by.get(p, []), key=lambda r: r["seed"])
            if not runs:
                out.append("not run")
                continue
            m, sd = _mean_sd([r["return"] for r in runs])
            took = sum(r["took_a"] for r in runs)
            q = sum(r["queries"] for r in runs) / len(runs)
            out.append(f"{m:.1f} [{sd:.1f}]; {took}/{len(runs)}; {q:.1f}")
        lines.append(f"| `{spec}` | " + " | ".join(out) + " |")
    lines.append("")
    lines.append("The paper's Early4-30: BAMCP++ 25.9 [1.9], MCCH 22.8 [11], First-N 24.5 [2.5].")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run the missing seeds and append them to the records")
    r.add_argument("--sims", type=int, default=20000)
    r.add_argument("--seeds", type=int, default=20)
    r.add_argument("--agents", default=",".join(AGENTS), help=f"comma-separated, of {', '.join(AGENTS)}")
    r.add_argument("--pays", default=",".join(PLACEMENTS), help="comma-separated, of last, first, fork")
    r.add_argument("--records", type=Path, default=RECORDS)
    t = sub.add_parser("table", help="print the table from the records")
    t.add_argument("--records", type=Path, default=RECORDS)
    a = ap.parse_args(argv)
    if a.command == "table":
        print(table(a.records))
        return 0
    agents = [x for x in a.agents.split(",") if x]
    placements = [x for x in a.pays.split(",") if x]
    bad = [x for x in agents if x not in AGENTS] + [x for x in placements if x not in PLACEMENTS]
    if bad:
        print(f"early_fork_placement: unknown {bad[0]!r}; agents: {', '.join(AGENTS)}; pays: last, first, fork",
              file=sys.stderr)
        return 2
    return run_all(a.sims, a.seeds, agents, placements, a.records)


if __name__ == "__main__":
    raise SystemExit(main())
