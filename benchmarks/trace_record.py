"""Rerun one recorded run with its per-step arrays: where did it query, which chain did it take?

    python benchmarks/trace_record.py docs/results/table1-v2-paper/runs.jsonl "Early4-30|BAMCP++||3"

Table 1's records keep no per-step arrays; a run's result depends only on its record's specs
and seed, so rerunning it reproduces it (``same`` says whether return and queries agree) and
adds them. Prints one JSON line: the queried ``(state, action, reward)`` triples and the fork
action of every episode (``A``/``B``, Early Fork's chains).
"""

import json
import sys

from arlkit.experiments.execute import execute_cell
from arlkit.experiments.jsonl import read_records


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python benchmarks/trace_record.py RUNS.jsonl KEY", file=sys.stderr)
        return 2
    path, key = argv
    old = read_records(path).records[key]
    cell = {k: old[k] for k in ("key", "experiment", "group", "agent", "point", "group_point", "rep", "seed",
                                "env_spec", "agent_spec", "episodes", "steps", "cost", "mode")}
    new = execute_cell({**cell, "record": ["states", "actions", "queried", "rewards"], "chunk_sims": 0})
    steps = list(zip(new["states"], new["actions"], new["queried"], new["rewards"]))
    print(json.dumps({"key": key, "same": (new["return"], new["queries"]) == (old["return"], old["queries"]),
                      "return": new["return"], "queries": new["queries"],
                      "queried": [(s, a, r) for s, a, q, r in steps if q],
                      "fork_actions": "".join("AB"[a] for s, a, _, _ in steps if s == 0)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
