"""The ``bench`` command (registered by the built-in ``commands`` plugin); what it measures
is :mod:`arlkit.bench`."""

from __future__ import annotations

import argparse
import json
import os

from arlkit.bench import MAX_NOJIT_SIMS, main_bench
from arlkit.cli.common import bounded, result_stream
from arlkit.params import shown

__all__ = ["add_arguments", "handle", "parse_threads"]


def add_arguments(p):
    from arlkit.search.planner import MAX_SIMS

    p.add_argument("--sims", type=bounded(int, ge=1, le=MAX_SIMS), default=20000,
                   help="simulations per timed search (default 20000)")
    p.add_argument("--repeats", type=bounded(int, ge=1, le=1000), default=3, help="timed searches per case (default 3)")
    p.add_argument("--nojit-sims", type=bounded(int, ge=1, le=MAX_NOJIT_SIMS), default=300,
                   help=f"simulations per JIT-disabled search (default 300, at most {MAX_NOJIT_SIMS:,})")
    p.add_argument("--quick", action="store_true", help="only the bandit case")
    p.add_argument("--json", action="store_true", help="print JSON only")
    p.add_argument("--threads", type=parse_threads, default=(), metavar="N,N,...",
                   help="also time each planner with threads=N (root-parallel search, the same total "
                        "simulations), alternated in the same run, e.g. 1,2")


def parse_threads(text: str) -> tuple[int, ...]:
    """``--threads``: a comma list of thread counts, each 1..MAX_THREADS (``auto``: the cores
    this process may use)."""
    from arlkit.search.planner import MAX_THREADS, available_cores

    counts = []
    for item in text.split(","):
        item = item.strip()
        try:
            n = available_cores() if item == "auto" else int(item)
        except ValueError:
            n = 0
        if not 1 <= n <= MAX_THREADS:
            raise argparse.ArgumentTypeError(f"must be a comma list of integers 1..{MAX_THREADS} (or auto), "
                                             f"got {shown(text)}")
        counts.append(n)
    return tuple(counts)


def handle(args):
    res = main_bench(args.sims, args.repeats, args.nojit_sims, args.quick, threads=args.threads)
    if args.json:
        print(json.dumps(res, indent=2), file=result_stream())
    else:
        print(f"{'case':34s} {'sims/s':>10s} {'trans/s':>12s} {'cpu trans/s':>12s} {'B/node':>7s} {'x no-JIT':>9s}")
        for k, v in res["cases"].items():
            print(f"{k:34s} {v['sims_per_s']:10.0f} {v['transitions_per_s']:12.3g} {v['cpu_transitions_per_s']:12.3g} "
                  f"{v['bytes_per_node']:7.0f} {v['jit_speedup']:9.0f}")
        for label, r in res["bamcp++_cost_ratio"].items():
            print(f"{label}: BAMCP++ cost per transition / BAMCP's = {r['wall']:.3f} (wall), {r['cpu']:.3f} (cpu)")
        if "threads" in res:
            counts = res["threads"]["counts"]
            print(f"root-parallel search, {res['sims']} simulations per decision in total, alternated; "
                  f"cores busy = process CPU / wall ({res['cores_available']} cores available):")
            print(f"{'case':34s} " + " ".join(f"{f'threads={n}':>10s}" for n in counts)
                  + "".join(f" {f'x{n} wall':>7s} {'busy':>5s} {f'x{n} cpu':>7s}" for n in counts[1:]))
            rows = dict(res["threads"]["cases"], **{"machine (memory loop, no search)": res["threads"]["machine"]})
            for k, v in rows.items():
                print(f"{k:34s} " + " ".join(f"{v[str(n)]['decision_s'] * 1e3:8.1f}ms" for n in counts)
                      + "".join(f" {v[str(n)]['speedup']:7.2f} {v[str(n)]['cores_busy']:5.2f} "
                                f"{v[str(n)]['cpu_speedup']:7.2f}" for n in counts[1:]))
        print(f"peak RSS {res['peak_rss_mb']} MB, wall {res['wall_s']} s, load average {os.getloadavg()[0]:.2f}")
    return 0
