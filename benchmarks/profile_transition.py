"""Where a simulated transition's time goes: the search kernel's phases timed and counted.

    python benchmarks/profile_transition.py                 # cycle counts per phase (native)
    python benchmarks/profile_transition.py --cachegrind    # instructions and simulated cache misses

Each case searches from the task's first real step, from a fresh root, with the planner's own
composed kernel and arguments (captured from its first compiled call), at a fixed budget and seed.

**Phases** (the default). :func:`profiled_simulations` is a copy of
:func:`arlkit.search.kernel.run_simulations` (the parts inlined the same way) that reads the
CPU's time-stamp counter (``llvm.readcyclecounter``, about 20-40 cycles a read) around each
phase: a simulation's start (the rollout's ``begin``), the descent through the tree, the
rollout, the backup. That coarse split reads the counter about five times a simulation, so it
barely disturbs what it measures (the script prints its total against the unmodified kernel's).
A second, fine run also times each tree step's three parts (the expansion's ``ready`` plus the
selection's ``select``; the belief draws of ``_sim_step`` plus ``learn``; the lookup of the
observation's child and, when missing, the new node) and each rollout step's (``choose``, the
draws, ``learn``), less an empty region timed in place; on this machine (a shared VM) that empty
region cost as much as a step (30-330 counts), so those shares are in ``--json`` only and the
table quotes the coarse split. The fine run also counts what each phase did: tree and rollout
steps, nodes made, sibling links walked per lookup, transition rows a simulation drew from first
(their ``S`` counts zeroed). The copy builds the same tree as the kernel, bit for bit (the script
checks it on every run; tests/test_profile_transition.py too), so it runs the same simulations.

**Instructions and cache misses** (``--cachegrind``): the script runs itself under valgrind's
callgrind with a cache simulator and counts, for one whole search of each case (the region
switched on and off around the compiled call with callgrind's client requests, a tiny C helper
compiled on the fly; a 0-simulation call is measured and subtracted), the instructions, L1 data
misses, misses of a last level sized as this machine's L2 (512 KB, 8 ways) and, in a second
run, as its L3 (32 MB, 16 ways; ``--levels L2`` skips it), branches, mispredicted branches
(callgrind's simple predictor) and indirect branches (calls through a pointer and their returns),
per simulated transition.
Valgrind runs the numba-compiled code it is given (the cache on disk, compiled natively first),
so these count the real kernel's instructions.
"""

from __future__ import annotations

import argparse
import ctypes
import inspect
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba as nb
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from arlkit.search import kernel as K
from arlkit.search.belief_model import sim_step as _sim_step
from arlkit.search.kernel import EXPAND, ROLLOUT, _find_child, _new_node
from arlkit.search.tree import SearchTree

__all__ = ["CASES", "PLANNERS", "capture", "replay", "profiled_simulations", "profile_case", "main"]

#: (label, env spec, episodes, steps): the bench's Double-Loop and random MDP, and Early Fork.
CASES = [
    ("double-loop", "double-loop:l=4", None, 1000),
    ("random-mdp", "random-mdp:seed=0", None, 100),
    ("early-fork", "early-fork:n=4", 30, None),
]
PLANNERS = {"bamcp": "bamcp:sims={sims}", "bamcp++": "bamcp++:sims={sims}"}

# Phase slots of the cycle array.
BEGIN, DESCENT, ROLLOUT_PHASE, BACKUP, T_SELECT, T_DRAW, T_LOOKUP, R_CHOOSE, R_DRAW, R_LEARN, T_EMPTY, R_EMPTY = \
    range(12)
PHASES = ["begin", "descent", "rollout", "backup", "tree: ready+select", "tree: draws+learn",
          "tree: child lookup/new node", "rollout: choose", "rollout: draws", "rollout: learn",
          "tree: empty region", "rollout: empty region"]
# Count slots.
C_SIMS, C_TREE_STEPS, C_ROLLOUT_STEPS, C_NEW_NODES, C_SIBLINGS, C_FRESH_TREE, C_FRESH_ROLLOUT, C_CLOCKS = range(8)


@intrinsic
def _cycles(typingctx):
    """The time-stamp counter (``rdtsc`` on x86): constant-rate, not serialising."""
    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), []),
                                            "llvm.readcyclecounter")
        return builder.call(fn, [])
    return types.int64(), codegen


def profiled_simulations(tree, belief, model, path, settings, params, work, n_sims, first_sim_id, cycles, counts,
                         fine):
    """:func:`arlkit.search.kernel.run_simulations` (the Beta-Bernoulli build, no part that reads
    the belief, no debug checks) with the phases timed into ``cycles`` (int64 ``[12]``, the
    slots above) and counted into ``counts`` (int64 ``[8]``); ``fine`` also times each step's
    parts and counts the lookups' sibling links and the first-touched rows (outside the timed
    parts). The parts are globals (``ready``, ``select``, ``backup``, ``begin``, ``choose``,
    ``learn``), bound by :func:`_compile`."""
    capacity = tree.node_state.shape[0]
    A = tree.edge_visits.shape[2]
    horizon = settings.horizon
    max_depth = settings.max_depth
    discount = settings.discount
    regular_rl = settings.regular_rl
    num_actions = settings.num_actions
    i_lo = 1 if regular_rl else 0
    L = settings.episode_length
    learn_all = regular_rl or settings.learn_unobserved
    root_left = L - settings.root_t % L
    steps_total = 0
    for k in range(n_sims):
        if tree.num_nodes[0] + 1 > capacity:
            return k, steps_total
        c0 = _cycles()
        sim_id = first_sim_id + k
        begin(work.rollout, work.q_m, params.rollout)
        c1 = _cycles()
        cycles[BEGIN] += c1 - c0
        node = 0
        s = np.int64(tree.node_state[0])
        t = np.int64(settings.root_t)
        depth = np.int64(0)
        left = root_left
        leaf_return = 0.0
        rolled = False
        while True:
            if t >= horizon or depth >= max_depth:
                break
            f0 = _cycles() if fine else 0
            remaining = min(horizon - t, max_depth - depth)
            opened = ready(np.int64(tree.node_visits[node]), depth, remaining, np.int64(tree.node_children[node]),
                           params.expansion)
            if opened < ROLLOUT or opened > EXPAND:
                return k, steps_total
            if opened == ROLLOUT:
                c2 = _cycles()
                cycles[DESCENT] += c2 - c1
                rolled = True
                g = 0.0
                disc = 1.0
                rs = s
                rt = t
                rd = depth
                rleft = left
                while rt < horizon and rd < max_depth:
                    g0 = _cycles() if fine else 0
                    ra = choose(work.rollout, params.rollout, rs, num_actions[rs])
                    if ra < 0 or ra >= num_actions[rs]:
                        return k, steps_total
                    if fine:
                        if model.next_stamp[rs, ra] != sim_id and not belief.transitions.known[rs, ra]:
                            counts[C_FRESH_ROLLOUT] += 1
                    g1 = _cycles() if fine else 0
                    r, s2, ep_end = _sim_step(rs, ra, sim_id, belief, model, settings, regular_rl, rleft == 1)
                    g2 = _cycles() if fine else 0
                    if learn_all:
                        learn(work.rollout, params.rollout, rs, ra, r, s2, ep_end, num_actions[s2])
                    if fine:
                        g3 = _cycles()
                        g4 = _cycles()  # an empty region: what a read costs in this loop
                        cycles[R_CHOOSE] += g1 - g0
                        cycles[R_DRAW] += g2 - g1
                        cycles[R_LEARN] += g3 - g2
                        cycles[R_EMPTY] += g4 - g3
                        counts[C_CLOCKS] += 5
                    g += disc * r
                    disc *= discount
                    rs = s2
                    rt += 1
                    rd += 1
                    rleft = L if ep_end else rleft - 1
                    steps_total += 1
                    counts[C_ROLLOUT_STEPS] += 1
                leaf_return = g
                c1 = _cycles()
                cycles[ROLLOUT_PHASE] += c1 - c2
                counts[C_CLOCKS] += 2
                break
            i_hi = 2 if (opened == EXPAND or regular_rl) else 1
            i, a = select(tree, node, depth, max_depth, num_actions[s], i_lo, i_hi, work.selection, params.selection)
            if i < i_lo or i >= i_hi or a < 0 or a >= num_actions[s]:
                return k, steps_total
            if fine:
                if model.next_stamp[s, a] != sim_id and not belief.transitions.known[s, a]:
                    counts[C_FRESH_TREE] += 1
            f1 = _cycles() if fine else 0
            r, s2, ep_end = _sim_step(s, a, sim_id, belief, model, settings, i == 1, left == 1)
            steps_total += 1
            counts[C_TREE_STEPS] += 1
            net = r
            reward_bit = -1
            if i == 1:
                reward_bit = 1 if r > 0.0 else 0
                net = r - settings.cost
                learn(work.rollout, params.rollout, s, a, r, s2, ep_end, num_actions[s2])
            elif settings.learn_unobserved:
                learn(work.rollout, params.rollout, s, a, r, s2, ep_end, num_actions[s2])
            fd = _cycles() if fine else 0
            f2 = fd
            if fine:
                c = tree.edge_child[node, i, a]
                while c >= 0 and not (tree.node_state[c] == s2 and tree.node_reward[c] == reward_bit):
                    counts[C_SIBLINGS] += 1
                    c = tree.node_sibling[c]
                f2 = _cycles()
            path.node[depth] = node
            path.edge[depth] = i * A + a
            path.net[depth] = net
            child = _find_child(tree, node, i, a, s2, reward_bit)
            if child < 0:
                child = _new_node(tree, s2, depth + 1, node, i * A + a, reward_bit, net)
                tree.node_sibling[child] = tree.edge_child[node, i, a]
                tree.edge_child[node, i, a] = child
                tree.node_children[node] += 1
                counts[C_NEW_NODES] += 1
            if fine:
                f3 = _cycles()
                f4 = _cycles()  # an empty region: what a read costs in this loop
                cycles[T_EMPTY] += f4 - f3
                cycles[T_SELECT] += f1 - f0
                cycles[T_DRAW] += fd - f1
                cycles[T_LOOKUP] += f3 - f2
                counts[C_CLOCKS] += 6
            node = child
            s = np.int64(s2)
            t += 1
            depth += 1
            left = L if ep_end else left - 1
        c2 = _cycles()
        if not rolled:
            cycles[DESCENT] += c2 - c1
        path.node[depth] = node
        backup(tree, path, depth, leaf_return, discount, params.backup)
        c3 = _cycles()
        cycles[BACKUP] += c3 - c2
        counts[C_CLOCKS] += 4
        counts[C_SIMS] += 1
    return n_sims, steps_total


_PART_SLOTS = ("ready", "select", "backup", "begin", "choose", "learn")
_compiled: dict = {}


def _compile(agent):
    """:func:`profiled_simulations` with ``agent``'s parts bound as globals and inlined, as
    :mod:`arlkit.search.composed` binds them into the kernel (compiled in memory, once per
    combination of parts)."""
    kernels = agent.kernels
    if agent._categorical or agent._debug or kernels.wants_belief:
        raise SystemExit("profile_transition: only Beta-Bernoulli planners without belief-reading parts or debug")
    fns = {slot: getattr(kernels, slot) for slot in ("ready", "select", "backup", "begin", "choose", "learn")}
    key = tuple(getattr(f, "py_func", f) for f in fns.values())
    if key not in _compiled:
        inline = nb.njit(nogil=True, _nrt=False, inline="always", error_model="numpy")
        namespace = dict(globals())
        namespace.update({slot: inline(getattr(f, "py_func", f)) for slot, f in fns.items()})
        exec(compile(inspect.getsource(profiled_simulations), __file__, "exec"), namespace)
        _compiled[key] = nb.njit(nogil=True, _nrt=False, error_model="numpy")(namespace["profiled_simulations"])
    return _compiled[key]


def capture(env, episodes, steps, planner_spec):
    """The planner built on the task and the arguments of its first compiled call at the first
    real step, copied before the call: ``{"agent", "kernel", "belief", "settings", "params",
    "ws", "q_m", "view", "state", "A", "max_depth"}``."""
    from arlkit import make_agent_config, make_problem

    task = make_problem(env, episodes=episodes, steps=steps).task()
    agent = make_agent_config(planner_spec.format(sims=10)).build(task, 0)
    seen = {}
    run = agent._run

    def recording_run(tree, belief, model, path, settings, work, n, first_sim_id):
        if not seen:
            seen.update(belief=belief, settings=settings, ws=work.rollout.copy(), q_m=work.q_m.copy(),
                        view=work.belief, max_depth=path.node.shape[0] - 1)
        return run(tree, belief, model, path, settings, work, n, first_sim_id)

    agent._run = recording_run
    agent.action_info(0, task.start_state)
    agent._run = run
    return dict(seen, agent=agent, kernel=agent._kernel, params=agent._params, state=int(task.start_state),
                A=int(task.max_actions), S=int(task.num_states))


def replay(cap, n_sims, seed, kernel=None, extra=()):
    """One search of ``n_sims`` simulations from a fresh root with the captured arguments and
    the kernel RNG seeded with ``seed``: ``(tree, transitions, thread CPU seconds)``.
    ``kernel`` defaults to the planner's own; ``extra`` are arguments after ``first_sim_id``."""
    S, A = cap["S"], cap["A"]
    tree = SearchTree(A, capacity=n_sims + 2, max_nodes=n_sims + 2)
    K.new_root(tree.arrays, cap["state"])
    model = K.new_model_scratch(S, A)
    path = K.new_path_scratch(cap["max_depth"])
    work = K.PartWork(cap["ws"].copy(), cap["q_m"], np.zeros((cap["max_depth"] + 1, 4)), cap["view"])
    kernel = kernel or cap["kernel"]
    K.seed_rng(seed)
    c0 = time.thread_time()
    done, transitions = kernel(tree.arrays, cap["belief"], model, path, cap["settings"], cap["params"], work,
                               n_sims, 1, *extra)
    cpu = time.thread_time() - c0
    if done != n_sims or path.fault[0] != 0:
        raise SystemExit(f"profile_transition: the search stopped after {done} of {n_sims} simulations")
    return tree, int(transitions), cpu


def same_tree(a: SearchTree, b: SearchTree) -> bool:
    """Whether two trees hold the same nodes and edges, bit for bit."""
    n = a.num_nodes
    return n == b.num_nodes and all(np.array_equal(x[:n], y[:n]) for x, y in zip(a.arrays[:-1], b.arrays[:-1]))


@nb.njit(nogil=True)
def _read_counter():
    return _cycles()


@nb.njit(nogil=True)
def _counter_cost(n):
    """The smallest difference of two back-to-back counter reads over ``n`` tries: what one
    read adds to a timed interval."""
    best = 1 << 62
    for _ in range(n):
        a = _cycles()
        b = _cycles()
        best = min(best, b - a)
    return best


def counter_hz() -> float:
    """The time-stamp counter's rate, against ``time.perf_counter`` over 0.2 s."""
    _read_counter()  # compiled before the interval
    t0, c0 = time.perf_counter(), _read_counter()
    time.sleep(0.2)
    return (_read_counter() - c0) / (time.perf_counter() - t0)


def profile_case(cap, sims, repeats, seed=1):
    """The phase table of one case: the unmodified kernel, the coarse and the fine build
    alternated ``repeats`` times (after one untimed run of each); every build's tree is checked
    against the kernel's."""
    profiled = _compile(cap["agent"])
    runs = {"kernel": [], "coarse": [], "fine": []}
    totals = {"coarse": np.zeros(12, np.int64), "fine": np.zeros(12, np.int64)}
    counts = {"coarse": np.zeros(8, np.int64), "fine": np.zeros(8, np.int64)}
    reference = None
    for r in range(repeats + 1):
        for name in runs:
            if name == "kernel":
                tree, transitions, cpu = replay(cap, sims, seed)
                reference = tree if reference is None else reference
            else:
                cyc, cnt = np.zeros(12, np.int64), np.zeros(8, np.int64)
                tree, transitions, cpu = replay(cap, sims, seed, profiled, (cyc, cnt, name == "fine"))
                if not same_tree(tree, reference):
                    raise SystemExit("profile_transition: the profiled copy built another tree than the kernel: "
                                     "it no longer matches arlkit/search/kernel.py")
                if r > 0:
                    totals[name] += cyc
                    counts[name] += cnt
            if r > 0:
                runs[name].append((cpu, transitions))
    return runs, totals, counts


def _ns_per(runs):
    cpu = sum(c for c, _ in runs)
    return 1e9 * cpu / sum(n for _, n in runs)


def timing_rows(results) -> list[dict]:
    """Per case and planner: the kernel's and the coarse build's CPU ns per transition, each
    coarse phase's ns per transition (its share of the coarse build's counter time, of that
    build's CPU time), the fine shares within the descent and the rollout, and the counts."""
    rows = []
    for (case, planner), (runs, totals, counts) in results.items():
        coarse_ns = _ns_per(runs["coarse"])
        coarse = totals["coarse"][:4].astype(float)
        share = coarse / coarse.sum()
        c = counts["fine"]
        fine = totals["fine"].astype(float)
        # Each timed part less an empty region's cost, measured in place (its own loop, pipeline, caches).
        fine_tree = np.maximum(fine[T_SELECT:T_LOOKUP + 1] - fine[T_EMPTY], 0.0)
        fine_roll = np.maximum(fine[R_CHOOSE:R_LEARN + 1] - fine[R_EMPTY], 0.0)
        sims = int(c[C_SIMS])
        rows.append({
            "case": case, "planner": planner, "kernel_ns": _ns_per(runs["kernel"]), "coarse_ns": coarse_ns,
            "phase_ns": dict(zip(PHASES[:4], (share * coarse_ns).tolist())),
            "descent_shares": dict(zip(("select", "draws", "lookup"), (fine_tree / max(fine_tree.sum(), 1.0)).tolist())),
            "rollout_shares": dict(zip(("choose", "draws", "learn"), (fine_roll / max(fine_roll.sum(), 1.0)).tolist())),
            "tree_steps_per_sim": c[C_TREE_STEPS] / sims, "rollout_steps_per_sim": c[C_ROLLOUT_STEPS] / sims,
            "siblings_per_lookup": c[C_SIBLINGS] / max(c[C_TREE_STEPS], 1),
            "new_rows_per_sim": (c[C_FRESH_TREE] + c[C_FRESH_ROLLOUT]) / sims,
            "new_nodes_per_sim": c[C_NEW_NODES] / sims,
            "empty_region_counts": [fine[T_EMPTY] / max(c[C_TREE_STEPS], 1), fine[R_EMPTY] / max(c[C_ROLLOUT_STEPS], 1)],
        })
    return rows


def timing_table(rows) -> str:
    """The Markdown table of :func:`timing_rows`: the coarse phases and the counts (the fine
    shares are in the JSON only: see the module's docstring)."""
    lines = ["| case | planner | ns/transition (kernel) | profiled (coarse) | tree steps/sim | rollout steps/sim "
             "| begin | descent | rollout | backup | nodes made/sim | siblings walked/lookup | rows first drawn/sim |",
             "|" + "---|" * 13]
    for r in rows:
        ns = list(r["phase_ns"].values())
        total = sum(ns)
        lines.append(
            f"| {r['case']} | {r['planner']} | {r['kernel_ns']:.1f} | {r['coarse_ns']:.1f} "
            f"| {r['tree_steps_per_sim']:.1f} | {r['rollout_steps_per_sim']:.1f} | "
            + " | ".join(f"{v:.1f} ({100 * v / total:.0f} %)" for v in ns)
            + f" | {r['new_nodes_per_sim']:.2f} | {r['siblings_per_lookup']:.2f} | {r['new_rows_per_sim']:.1f} |")
    return "\n".join(lines)


# --- cachegrind -------------------------------------------------------------------------------
_CG_SOURCE = r"""
#include <valgrind/callgrind.h>
void cg_start(void) { CALLGRIND_START_INSTRUMENTATION; }
void cg_stop(void) { CALLGRIND_STOP_INSTRUMENTATION; }
void cg_zero(void) { CALLGRIND_ZERO_STATS; }
void cg_dump(const char *label) { CALLGRIND_DUMP_STATS_AT(label); }
"""

#: The last levels simulated, as valgrind's ``--LL``: this machine's L2 (per core) and L3.
LAST_LEVELS = {"L2": "524288,8,64", "L3": "33554432,16,64"}
_EVENTS = ("Ir", "D1mr", "D1mw", "DLmr", "DLmw", "Bc", "Bcm", "Bi", "Bim")


def _helper(folder: Path) -> ctypes.CDLL:
    src, lib = folder / "cg.c", folder / "libcg.so"
    src.write_text(_CG_SOURCE)
    subprocess.run(["cc", "-O1", "-shared", "-fPIC", "-o", str(lib), str(src)], check=True)
    return ctypes.CDLL(str(lib))


def _callgrind_child(args):
    """Under callgrind: one dump per case and planner for 0 simulations and for ``--sims``."""
    cg = ctypes.CDLL(args.helper)
    out = {}
    for label, env, episodes, steps in _selected(args):
        for planner, spec in PLANNERS.items():
            cap = capture(env, episodes, steps, spec)
            replay(cap, 1, args.seed)  # resolve the dispatch before the counted region
            for n in (0, args.sims):
                cg.cg_start()
                cg.cg_zero()
                if n:
                    _, transitions, _ = replay(cap, n, args.seed)
                else:
                    tree = SearchTree(cap["A"], capacity=2)  # the same Python around a call of no simulation
                    transitions = 0
                    del tree
                cg.cg_dump(f"{label}/{planner}/{n}".encode())
                cg.cg_stop()
                out[f"{label}/{planner}/{n}"] = transitions
    print(json.dumps(out))


def _read_dumps(folder: Path) -> dict:
    counts = {}
    for f in sorted(folder.glob("cg.out*")):
        label, events, totals = None, None, None
        for line in f.read_text().splitlines():
            if line.startswith("desc: Trigger: Client Request: "):
                label = line.rsplit(": ", 1)[1].strip()
            elif line.startswith("events:"):
                events = line.split()[1:]
            elif line.startswith(("summary:", "totals:")):
                totals = [int(x) for x in line.split()[1:]]
        if label and events and totals:
            counts[label] = dict(zip(events, totals))
    return counts


def cachegrind(args) -> dict:
    """Per case and planner, per simulated transition: instructions, L1 data misses, last-level
    misses with the last level as the L2 and as the L3, mispredicted branches."""
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        _helper(folder)
        for level in args.levels:
            geometry = LAST_LEVELS[level]
            dumps = folder / level
            dumps.mkdir()
            cmd = ["valgrind", "--tool=callgrind", "--instr-atstart=no", "--cache-sim=yes", "--branch-sim=yes",
                   "--D1=32768,8,64", "--I1=32768,8,64", f"--LL={geometry}", f"--callgrind-out-file={dumps}/cg.out",
                   sys.executable, __file__, "--callgrind-child", "--helper", str(folder / "libcg.so"),
                   "--sims", str(args.sims), "--seed", str(args.seed)] + sum((["--case", c] for c in args.case), [])
            print(f"profile_transition: valgrind, last level = {level} ...", file=sys.stderr, flush=True)
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                raise SystemExit(f"profile_transition: valgrind failed: {proc.stderr.strip().splitlines()[-1:]}")
            transitions = json.loads(proc.stdout.strip().splitlines()[-1])
            counts = _read_dumps(dumps)
            for key, n in transitions.items():
                case, planner, sims = key.rsplit("/", 2)
                if sims == "0":
                    continue
                base = counts[f"{case}/{planner}/0"]
                full = counts[key]
                per = {e: (full.get(e, 0) - base.get(e, 0)) / n for e in _EVENTS}
                row = results.setdefault((case, planner), {"transitions": n, "sims": int(sims)})
                row["Ir"] = per["Ir"]
                row["L1 misses"] = per["D1mr"] + per["D1mw"]
                row[f"{level} misses"] = per["DLmr"] + per["DLmw"]
                row["branch mispredicts"] = per["Bcm"] + per["Bim"]
                row["branches"] = per["Bc"] + per["Bi"]
                row["indirect branches"] = per["Bi"]  # calls through a pointer and returns: numba's out-of-line draws
    return results


def cachegrind_table(results) -> str:
    lines = ["| case | planner | transitions/sim | instructions | L1d misses | L2 misses | L3 misses "
             "| branches | mispredicted | indirect |", "|" + "---|" * 10]
    for (case, planner), r in results.items():
        l2, l3 = r.get("L2 misses"), r.get("L3 misses")
        lines.append(f"| {case} | {planner} | {r['transitions'] / r['sims']:.1f} | {r['Ir']:.0f} "
                     f"| {r['L1 misses']:.2f} | {'-' if l2 is None else f'{l2:.3f}'} "
                     f"| {'-' if l3 is None else f'{l3:.4f}'} | {r['branches']:.1f} | {r['branch mispredicts']:.2f} "
                     f"| {r['indirect branches']:.2f} |")
    return "\n".join(lines)


def _selected(args):
    return [c for c in CASES if not args.case or c[0] in args.case]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sims", type=int, default=20000, help="simulations per search (default 20000, as the bench)")
    p.add_argument("--repeats", type=int, default=5, help="timed searches per build (default 5)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--case", action="append", default=[], choices=[c[0] for c in CASES])
    p.add_argument("--cachegrind", action="store_true", help="count instructions and simulated cache misses")
    p.add_argument("--levels", type=lambda text: text.split(","), default=list(LAST_LEVELS),
                   help="last levels to simulate, a comma list of L2 and L3 (default both: two valgrind runs)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--callgrind-child", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--helper", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.callgrind_child:
        _callgrind_child(args)
        return 0
    if args.cachegrind:
        unknown = sorted(set(args.levels) - set(LAST_LEVELS))
        if unknown:
            p.error(f"--levels: must be a comma list of {', '.join(LAST_LEVELS)}, got {','.join(args.levels)}")
        for label, env, episodes, steps in _selected(args):  # compile (or load) the kernels natively first
            for spec in PLANNERS.values():
                replay(capture(env, episodes, steps, spec), 1, args.seed)
        results = cachegrind(args)
        if args.json:
            print(json.dumps({f"{c}/{p}": r for (c, p), r in results.items()}))
        else:
            print(cachegrind_table(results))
        return 0
    hz, read_cost = counter_hz(), _counter_cost(100000)
    results = {}
    for label, env, episodes, steps in _selected(args):
        for planner, spec in PLANNERS.items():
            print(f"profile_transition: {label} {planner} ...", file=sys.stderr, flush=True)
            results[(label, planner)] = profile_case(capture(env, episodes, steps, spec), args.sims, args.repeats,
                                                     args.seed)
    rows = timing_rows(results)
    if args.json:
        print(json.dumps({"counter_hz": hz, "read_cost": int(read_cost), "rows": rows}))
    else:
        print(f"counter: {hz / 1e9:.3f} GHz, two reads back to back differ by {read_cost} counts at least")
        print(timing_table(rows))
        print("an empty region between two counter reads, in place (tree step, rollout step): "
              + "; ".join(f"{r['case']} {r['planner']} {r['empty_region_counts'][0]:.0f}, "
                          f"{r['empty_region_counts'][1]:.0f}" for r in rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
