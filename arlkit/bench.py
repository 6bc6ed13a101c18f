"""What ``arlkit bench`` measures (its command is :mod:`arlkit.cli.bench`): planner throughput, memory, and the JIT-disabled ratio.

Each case builds BAMCP and BAMCP++ on a task and times whole searches at the task's first
real step (after one untimed warm-up search that also compiles), alternating the two so that
their ratio comes from the same stretch of time. It reports simulations and simulated
transitions per second (per wall second and per CPU second of the searching thread), tree
bytes per node, BAMCP++'s cost per simulated transition over BAMCP's, and the process's peak
memory. The same searches then run in a subprocess with ``NUMBA_DISABLE_JIT=1`` (fewer
simulations) and the per-transition speed ratio is reported.

With ``--threads 1,2``, each planner is also built with ``threads=N`` for every N listed
(root-parallel search, the same total simulations), and all of them alternate in the same
run: the wall time per decision at each N, its speed-up over ``threads=1``, how many cores
the process kept busy meanwhile (its CPU time over the wall time; below N on a machine
shared with other jobs), and the speed-up in CPU time: ``threads=1``'s CPU time over the
critical path of ``threads=N`` (per round of compiled calls, the slowest tree's CPU time),
which is what the wall-time speed-up would be with a free core per thread, less the
threads' hand-offs between rounds (CPU time includes the stalls on memory, so the trees'
competition for caches and memory bandwidth is in it).

Beside them it times the machine itself (:func:`machine_scaling`, no arlkit code): a compiled
loop of random reads and writes over a private 1 MiB array, one call alone against N calls
at once on N threads, each doing 1/N of the work, in short bursts between the cases. On a
machine whose cores are the process's own it scales as far as the cores go; where the
process shares the memory system with other jobs or virtual machines, its speed-up is the
most any search of that size could get at that time, and the searches' column reads against
it.
"""

from __future__ import annotations

import functools
import json
import os
import resource
import subprocess
import sys
import time

from arlkit.errors import ArlkitError

__all__ = ["CASES", "AGENTS", "MAX_NOJIT_SIMS", "bench_case", "bench_agents", "machine_scaling", "split_call",
           "compiled_memory_loop", "main_bench"]

#: (label, env spec, episodes or None, steps or None)
CASES = [
    ("bandit-T30", "bandit", 30, None),
    ("late-fork-n4-30ep", "late-fork:n=4", 30, None),
    ("random-mdp-100", "random-mdp:seed=0", None, 100),
    ("double-loop-l4-1000", "double-loop:l=4", None, 1000),
]
AGENTS = {"bamcp": "bamcp:sims={sims}", "bamcp++": "bamcp++:sims={sims}"}


def bench_agents(env_spec, episodes, steps, agent_specs: dict, sims, repeats, seed=0) -> dict:
    """Time whole searches at the first real step for each agent in ``agent_specs`` (name ->
    spec with ``{sims}``), alternating the agents' repeats so that their ratio is measured
    over the same stretch of time. Both wall time and the thread's CPU time are reported; on
    a machine shared with other jobs the CPU-time rates move less."""
    from arlkit import make_agent_config, make_problem
    from arlkit.search.tree import bytes_per_node

    problem = make_problem(env_spec, episodes=episodes, steps=steps)
    task = problem.task()
    agents = {name: make_agent_config(spec.format(sims=sims)).build(task, seed) for name, spec in agent_specs.items()}
    for agent in agents.values():
        agent.action_info(0, task.start_state)  # warm-up: compile or load the cache
    acc = {name: {"wall": 0.0, "cpu": 0.0, "process_cpu": 0.0, "search_cpu": 0.0, "critical_cpu": 0.0, "sims": 0,
                  "transitions": 0, "nodes": 0} for name in agents}
    for _ in range(repeats):
        for name, agent in agents.items():
            t0, c0, p0 = time.perf_counter(), time.thread_time(), time.process_time()
            _, info = agent.action_info(0, task.start_state)
            a = acc[name]
            a["cpu"] += time.thread_time() - c0
            a["process_cpu"] += time.process_time() - p0
            a["wall"] += time.perf_counter() - t0
            a["search_cpu"] += info.get("search_cpu_s", 0.0)
            a["critical_cpu"] += info.get("critical_cpu_s", 0.0)
            a["sims"] += info["sims"]
            a["transitions"] += info["transitions"]
            a["nodes"] = info["num_nodes"]
    out = {}
    for name, a in acc.items():
        out[name] = {"sims_per_s": a["sims"] / a["wall"], "transitions_per_s": a["transitions"] / a["wall"],
                     "cpu_transitions_per_s": a["transitions"] / max(a["cpu"], 1e-9),
                     "transitions_per_sim": a["transitions"] / max(a["sims"], 1), "nodes": a["nodes"],
                     "bytes_per_node": bytes_per_node(task.max_actions), "search_s": a["wall"] / repeats,
                     "cores_busy": a["process_cpu"] / a["wall"], "search_cpu_s": a["search_cpu"] / repeats,
                     "critical_cpu_s": a["critical_cpu"] / repeats}
    return out


def bench_case(env_spec, episodes, steps, agent_spec, sims, repeats, seed=0):
    """:func:`bench_agents` for one agent."""
    return bench_agents(env_spec, episodes, steps, {"agent": agent_spec}, sims, repeats, seed)["agent"]


_MACHINE_WORDS = 1 << 17  # a private 1 MiB of int64 per thread: beyond L1, within L2


def _memory_loop(n, seed, buf):
    """``n`` random read-modify-writes of ``buf`` (a power-of-two length), from an LCG."""
    x = seed
    acc = 0
    mask = buf.shape[0] - 1
    for i in range(n):
        x = (x * 6364136223846793005 + 1442695040888963407) & 0xFFFFFFFFFFFFFFFF
        j = (x >> 33) & mask
        acc ^= buf[j]
        buf[j] = acc + i
    return acc


@functools.lru_cache(maxsize=1)
def compiled_memory_loop():
    """:func:`_memory_loop`, compiled ``nogil`` (once per process), warmed up."""
    import numba
    import numpy as np

    loop = numba.njit(nogil=True, cache=False)(_memory_loop)
    loop(10, 1, np.zeros(8, dtype=np.int64))  # compile outside any timing
    return loop


def split_call(loop, bufs, pool, work: int, n: int) -> tuple[float, list[float]]:
    """``loop`` (``loop(iterations, seed, buf)``, compiled ``nogil``) split over ``n`` threads
    at once, ``work // n`` iterations each, thread ``k`` on ``bufs[k]`` (thread 0 is the
    caller, the others ``pool``'s): the wall time and each thread's CPU time."""

    def timed(k):
        c0 = time.thread_time()
        loop(work // n, k + 1, bufs[k])
        return time.thread_time() - c0

    t0 = time.perf_counter()
    futures = [pool.submit(timed, k) for k in range(1, n)]
    cpu = [timed(0)] + [f.result() for f in futures]
    return time.perf_counter() - t0, cpu


def machine_scaling(counts, repeats: int, work: int = 8_000_000, state: dict | None = None) -> dict:
    """Time :func:`_memory_loop` (``work`` iterations in all) alone and split over each N in
    ``counts`` at once (:func:`split_call`), ``repeats`` times alternated; with ``state`` (a
    dict), add to the totals it holds, so that bursts spread over a run make one measurement.
    Returns ``{N: {"wall_s", "cpu_s", "critical_cpu_s"}}`` (totals) per N."""
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np

    state = {} if state is None else state
    if "totals" not in state:
        state["bufs"] = [np.zeros(_MACHINE_WORDS, dtype=np.int64) for _ in range(max(counts))]
        state["pool"] = ThreadPoolExecutor(max(1, max(counts) - 1), thread_name_prefix="arlkit-bench-machine")
        state["totals"] = {n: {"wall_s": 0.0, "cpu_s": 0.0, "critical_cpu_s": 0.0} for n in counts}
    loop, totals = compiled_memory_loop(), state["totals"]
    for _ in range(repeats):
        for n in counts:
            wall, cpu = split_call(loop, state["bufs"], state["pool"], work, n)
            acc = totals[n]
            acc["wall_s"] += wall
            acc["cpu_s"] += sum(cpu)
            acc["critical_cpu_s"] += max(cpu)
    return totals


#: The most simulations a JIT-disabled search may take: numba's kernel run as Python is about
#: a thousand times slower, so 100,000 already take minutes (the default is 300).
MAX_NOJIT_SIMS = 100_000


def _nojit_child(args):
    env, episodes, steps, agent, sims, repeats, parent = json.loads(args)
    # The child dies with bench, however bench ends (SIGTERM, kill -9): not left under init.
    from arlkit.workers.parentwatch import die_with_parent, watch_process

    if not die_with_parent():
        watch_process(parent, interval=0.5)
    if os.getppid() != parent:
        os._exit(1)
    out = bench_case(env, episodes, steps, agent, sims, repeats)
    print(json.dumps(out))


def _run_nojit(env, episodes, steps, agent, sims, repeats):
    env_vars = dict(os.environ, NUMBA_DISABLE_JIT="1")
    payload = json.dumps([env, episodes, steps, agent, sims, repeats, os.getpid()])
    # subprocess.run kills the child when this process is interrupted (Ctrl-C, or SIGTERM,
    # which the CLI turns into the same KeyboardInterrupt)
    proc = subprocess.run([sys.executable, "-c", f"from arlkit.bench import _nojit_child; _nojit_child({payload!r})"],
                          capture_output=True, text=True, env=env_vars, timeout=600)
    if proc.returncode != 0:
        last = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else f"exit status {proc.returncode}"
        raise ArlkitError(f"bench: the JIT-disabled run of {agent} failed: {last}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _threaded(name: str, n: int) -> str:
    return name if n == 1 else f"{name}@threads={n}"


def main_bench(sims=20000, repeats=3, nojit_sims=300, quick=False, out=sys.stdout, progress=True, threads=()):
    """The bench's results as a dict; ``threads`` (e.g. ``(1, 2)``) adds the root-parallel
    timings (:mod:`arlkit.bench`'s docstring) under ``results["threads"]``."""
    from arlkit.search.planner import available_cores

    cases = CASES[:1] if quick else CASES
    counts = sorted({1, *threads}) if threads else []
    results = {"sims": sims, "repeats": repeats, "nojit_sims": nojit_sims, "python": sys.version.split()[0],
               "cpu_count": os.cpu_count(), "cores_available": available_cores(), "cases": {}}
    if counts:
        results["threads"] = {"counts": counts, "cases": {}}
    specs = {_threaded(name, n): spec + ("" if n == 1 else f",threads={n}")
             for name, spec in AGENTS.items() for n in (counts or [1])}
    started = time.perf_counter()
    machine = {}
    for label, env, episodes, steps in cases:
        if progress:
            print(f"bench: {label} ...", file=sys.stderr, flush=True)
        if counts:
            machine_scaling(counts, repeats, state=machine)
        timed = bench_agents(env, episodes, steps, specs, sims, repeats)
        if counts:
            machine_scaling(counts, repeats, state=machine)
        for name in AGENTS if counts else ():
            one = timed[name]
            results["threads"]["cases"][f"{label}/{name}"] = {str(n): {
                "decision_s": round(timed[_threaded(name, n)]["search_s"], 5),
                "speedup": round(one["search_s"] / timed[_threaded(name, n)]["search_s"], 3),
                "cores_busy": round(timed[_threaded(name, n)]["cores_busy"], 2),
                "cpu_speedup": round(one["search_cpu_s"] / max(timed[_threaded(name, n)]["critical_cpu_s"], 1e-9), 3),
            } for n in counts}
        for name, agent in AGENTS.items():
            jit = timed[name]
            nojit = _run_nojit(env, episodes, steps, agent, nojit_sims, 1)
            jit["nojit_transitions_per_s"] = nojit["transitions_per_s"]
            jit["jit_speedup"] = jit["transitions_per_s"] / nojit["transitions_per_s"]
            results["cases"][f"{label}/{name}"] = {k: (round(v, 3) if isinstance(v, float) else v)
                                                  for k, v in jit.items()}
        # BAMCP++'s cost per simulated transition over BAMCP's, measured in the same run.
        results.setdefault("bamcp++_cost_ratio", {})[label] = {
            "wall": round(timed["bamcp"]["transitions_per_s"] / timed["bamcp++"]["transitions_per_s"], 3),
            "cpu": round(timed["bamcp"]["cpu_transitions_per_s"] / timed["bamcp++"]["cpu_transitions_per_s"], 3)}
    if counts:
        machine["pool"].shutdown()
        one = machine["totals"][1]
        results["threads"]["machine"] = {str(n): {
            "decision_s": round(m["wall_s"] / (2 * repeats * len(cases)), 5),
            "speedup": round(one["wall_s"] / m["wall_s"], 3),
            "cores_busy": round(m["cpu_s"] / m["wall_s"], 2),
            "cpu_speedup": round(one["cpu_s"] / max(m["critical_cpu_s"], 1e-9), 3),
        } for n, m in machine["totals"].items()}
    results["peak_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    results["wall_s"] = round(time.perf_counter() - started, 1)
    return results
