"""Is a threads=2 search slowed by arlkit or by the machine? Pairs over time, with two controls.

    python benchmarks/threads_contention.py --env bandit --episodes 30 --seconds 40

For ``--seconds`` each, three things alternate one call alone against two at once, on two
threads, pair after pair: (1) ``bamcp++:sims=SIMS`` with ``threads=1`` against ``threads=2``
(one decision at the first real step); (2) a compiled loop of pure arithmetic, no memory
traffic (:func:`arithmetic_loop`); (3) the bench's memory loop, random reads and writes over a
private 1 MiB array per thread (:func:`arlkit.bench.compiled_memory_loop`). A pair is *quiet* when
the two threads' CPU time adds up to at most 1.1 times the one call's: nothing slowed the
threads down when both ran. For each it prints (JSON) the pairs, the quiet fraction, and the
median wall ratio (two threads over one) in all pairs, the quiet ones and the others.

On a machine whose cores are the process's own, every pair is quiet. Where the memory system
is shared with other jobs or virtual machines, the memory loop and the search lose pairs to
contention at the same times and the arithmetic loop does not: the threads then wait on
memory, not on arlkit.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

from arlkit import make_agent_config, make_problem
from arlkit.bench import compiled_memory_loop, split_call


@numba.njit(nogil=True)
def arithmetic_loop(n, seed, buf):
    """``n`` steps of a 64-bit LCG in registers (``buf`` unused: the same signature as the memory loop)."""
    x = seed
    acc = 0
    for _ in range(n):
        x = (x * 6364136223846793005 + 1442695040888963407) & 0xFFFFFFFFFFFFFFFF
        acc ^= x >> 33
    return acc


def _summary(one_wall, one_cpu, two_wall, two_cpu) -> dict:
    w1, c1, w2, c2 = (np.asarray(v) for v in (one_wall, one_cpu, two_wall, two_cpu))
    ratio = w2 / w1
    quiet = c2 <= 1.1 * c1
    return {"pairs": int(len(ratio)), "one_call_ms": round(float(np.median(w1)) * 1e3, 2),
            "quiet_fraction": round(float(quiet.mean()), 3),
            "wall_ratio": round(float(np.median(ratio)), 3),
            "wall_ratio_quiet": round(float(np.median(ratio[quiet])), 3) if quiet.any() else None,
            "wall_ratio_contended": round(float(np.median(ratio[~quiet])), 3) if (~quiet).any() else None}


def time_search(env: str, episodes: int, sims: int, seconds: float) -> dict:
    task = make_problem(env, episodes=episodes).task()
    agents = {n: make_agent_config(f"bamcp++:sims={sims},threads={n}").build(task, 0) for n in (1, 2)}
    for agent in agents.values():
        for _ in range(2):
            agent.action_info(0, task.start_state)  # compile, and size the trees
    rows = {1: [], 2: []}
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        for n, agent in agents.items():
            t0 = time.perf_counter()
            _, info = agent.action_info(0, task.start_state)
            rows[n].append((time.perf_counter() - t0, info["search_cpu_s"]))
    (w1, c1), (w2, c2) = (zip(*rows[1]), zip(*rows[2]))
    return _summary(w1, c1, w2, c2)


def time_loop(loop, work: int, seconds: float) -> dict:
    """``loop`` alone against split over two threads (:func:`arlkit.bench.split_call`), pair after pair."""
    bufs = [np.zeros(1 << 17, dtype=np.int64) for _ in range(2)]
    loop(10, 1, bufs[0])
    out = ([], [], [], [])
    with ThreadPoolExecutor(1) as pool:
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            for n, wall, cpu in ((1, out[0], out[1]), (2, out[2], out[3])):
                w, c = split_call(loop, bufs, pool, work, n)
                wall.append(w)
                cpu.append(sum(c))
    return _summary(*out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="bandit")
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--sims", type=int, default=20000)
    ap.add_argument("--seconds", type=float, default=40.0, help="for each of the three (default 40)")
    ap.add_argument("--work", type=int, default=8_000_000, help="loop iterations of one control call")
    args = ap.parse_args(argv)
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    result = {"started": started, "search": {"env": args.env, "episodes": args.episodes, "sims": args.sims,
                                             **time_search(args.env, args.episodes, args.sims, args.seconds)},
              "arithmetic_loop": time_loop(arithmetic_loop, args.work, args.seconds),
              "memory_loop": time_loop(compiled_memory_loop(), args.work, args.seconds)}
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
