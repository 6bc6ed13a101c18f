"""Root-parallel search (issue 25): ``threads=N`` trees from the same root, merged at the root."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from arlkit import make_agent_config, make_problem
from arlkit.errors import SpecError
from arlkit.search.planner import available_cores, tree_seed
from arlkit.search.tree import SearchTree, merged_root

#: A search small enough for a test and big enough to grow its trees past their first capacity.
_ENV, _EPISODES, _SEED = "late-fork:n=2,transitions=unknown", 3, 5


def _task():
    return make_problem(_ENV, episodes=_EPISODES).task()


def _search(spec, seed=_SEED, max_chunk=None):
    task = _task()
    agent = make_agent_config(spec).build(task, seed)
    if max_chunk is not None:
        agent.max_chunk = max_chunk
    return agent.action_info(0, task.start_state)


def _arrays(tree):
    n = tree.num_nodes
    return {name: getattr(tree.arrays, name)[:n].copy() for name in tree.arrays._fields if name != "num_nodes"}


def _assert_same_tree(a, b):
    assert a.num_nodes == b.num_nodes
    for name, values in _arrays(a).items():
        np.testing.assert_array_equal(values, _arrays(b)[name], err_msg=name)


def test_threads_1_is_the_one_tree_search():
    d0, a = _search("bamcp++:sims=400,k=3,capacity=64")
    d1, b = _search("bamcp++:sims=400,k=3,capacity=64,threads=1")
    assert tuple(d0) == tuple(d1) and b["threads"] == 1 and len(b["trees"]) == 1
    _assert_same_tree(a["tree"], b["tree"])


@pytest.mark.parametrize("preset", ["bamcp", "bamcp++", "bamcp-paper", "bamcp++-paper"])
def test_same_seed_and_threads_give_the_same_search(preset):
    spec = f"{preset}:sims=801,capacity=64,threads=3"
    d0, a = _search(spec)
    d1, b = _search(spec, max_chunk=37)  # other rounds, same trees: each tree's stream is its own
    assert tuple(d0) == tuple(d1)
    assert a["threads"] == 3 and [t.num_nodes for t in a["trees"]] == [t.num_nodes for t in b["trees"]]
    for ta, tb in zip(a["trees"], b["trees"]):
        _assert_same_tree(ta, tb)
    for key in ("root_q", "root_q_se", "root_visits"):
        np.testing.assert_array_equal(a[key], b[key])
    assert b["chunks"] > a["chunks"]
    # and another seed gives another search
    _, c = _search(spec, seed=_SEED + 1)
    assert not np.array_equal(a["root_visits"], c["root_visits"]) or a["num_nodes"] != c["num_nodes"]


def test_each_tree_is_the_one_tree_search_of_its_seed():
    """Tree 0 of threads=2 draws from the step seed (it is the threads=1 search of its share
    of the simulations); tree 1 from its own stream, which is another search."""
    _, two = _search("bamcp++:sims=600,k=3,capacity=64,threads=2")
    _, one = _search("bamcp++:sims=300,k=3,capacity=64")
    _assert_same_tree(two["trees"][0], one["tree"])
    assert [int(t.arrays.edge_visits[0].sum()) for t in two["trees"]] != [0, 0]
    first, second = (_arrays(t) for t in two["trees"])
    assert any(first[k].shape != second[k].shape or not np.array_equal(first[k], second[k]) for k in first)
    seeds = {tree_seed(12345, k) for k in range(8)}
    assert len(seeds) == 8 and tree_seed(12345, 0) == 12345 and all(0 <= s < 2**31 for s in seeds)


def test_merged_root_is_the_statistics_of_all_returns():
    """Each tree's root edge holds the mean and Welford second moment of its own returns; the
    merge must give the mean and the SE of the mean of all the returns together."""
    rng = np.random.default_rng(0)
    A = 3
    returns = {(k, i, a): rng.normal(i + a, 1.0 + a, size=rng.integers(0, 40)) for k in range(3)
               for i in range(2) for a in range(A)}
    returns[(0, 1, 2)] = returns[(1, 1, 2)] = returns[(2, 1, 2)] = np.array([])  # an edge no tree tried
    returns[(0, 0, 1)], returns[(1, 0, 1)], returns[(2, 0, 1)] = np.array([2.5]), np.array([]), np.array([])
    trees = []
    for k in range(3):
        tree = SearchTree(A, capacity=2)
        ar = tree.arrays
        ar.num_nodes[0] = 1
        ar.edge_q[0] = 7.0  # what an untried edge holds does not matter
        for i in range(2):
            for a in range(A):
                r = returns[(k, i, a)]
                ar.edge_visits[0, i, a] = len(r)
                if len(r):
                    ar.edge_q[0, i, a] = r.mean()
                    ar.edge_m2[0, i, a] = ((r - r.mean()) ** 2).sum()
        trees.append(tree)
    root = merged_root(trees)
    for i in range(2):
        for a in range(A):
            r = np.concatenate([returns[(k, i, a)] for k in range(3)])
            assert root["root_visits"][i, a] == len(r)
            if len(r) == 0:
                assert np.isnan(root["root_q"][i, a]) and np.isnan(root["root_q_se"][i, a])
                continue
            np.testing.assert_allclose(root["root_q"][i, a], r.mean(), rtol=1e-12)
            if len(r) < 2:
                assert np.isnan(root["root_q_se"][i, a])
            else:  # the m2 field is float32
                np.testing.assert_allclose(root["root_q_se"][i, a], r.std(ddof=1) / np.sqrt(len(r)), rtol=1e-6)
    one = merged_root(trees[:1])
    np.testing.assert_array_equal(one["root_q"], trees[0].root_q())
    np.testing.assert_array_equal(one["root_q_se"], trees[0].root_q_se())


def test_the_decision_and_info_see_the_merged_root():
    d, info = _search("bamcp++:sims=1000,k=3,threads=4,decision=max-visits")
    trees = info["trees"]
    assert info["sims"] == 1000 and len(trees) == 4 and info["tree"] is trees[0]
    assert info["num_nodes"] == sum(t.num_nodes for t in trees)
    np.testing.assert_array_equal(info["root_visits"], sum(t.root_visits() for t in trees))
    root = merged_root(trees)
    np.testing.assert_array_equal(info["root_q"], root["root_q"])
    i, a = np.unravel_index(np.argmax(info["root_visits"]), info["root_visits"].shape)
    assert (bool(d.query), d.action) == (bool(i), int(a))


def test_observers_see_the_merged_root_between_rounds():
    from arlkit.experiments.execute import RootTrace

    task = _task()
    agent = make_agent_config("bamcp++:sims=1200,k=3,threads=2").build(task, _SEED)
    trace = RootTrace(300)
    agent.attach_observers([trace])
    _, info = agent.action_info(0, task.start_state)
    assert [e["sims"] for e in trace.trace] == [300, 600, 900, 1200]
    assert trace.trace[-1]["root_visits"] == info["root_visits"].tolist()


def test_node_bound_is_shared_and_reuse_keeps_each_trees_subtree():
    _, info = _search("bamcp:sims=2000,max_nodes=60,threads=2")
    assert info["stopped_early"] and all(t.num_nodes <= 30 for t in info["trees"])
    task = _task()
    runs = []
    for _ in range(2):
        agent = make_agent_config("bamcp++:sims=800,k=3,threads=2,reuse=true").build(task, _SEED)
        d, first = agent.action_info(0, task.start_state)
        # a real outcome that tree 0 simulated (its most visited one)
        ar = first["tree"].arrays
        child = max(first["tree"].children(0, int(d.query), d.action), key=lambda c: ar.node_visits[c])
        s2, bit = int(ar.node_state[child]), int(ar.node_reward[child])
        agent.observe(0, task.start_state, d, None if bit < 0 else float(bit), s2, False)
        _, second = agent.action_info(1, s2)
        runs.append(second)
    assert runs[0]["reused_nodes"] > 0
    assert runs[0]["reused_nodes"] == runs[1]["reused_nodes"]
    np.testing.assert_array_equal(runs[0]["root_visits"], runs[1]["root_visits"])


def test_threads_auto_and_bad_values():
    task = _task()
    agent = make_agent_config("bamcp:sims=10,threads=auto").build(task, 0)
    assert agent.threads == available_cores() == len(os.sched_getaffinity(0))
    for bad in ("0", "-2", "1.5", "many", "257"):
        with pytest.raises(SpecError, match=r"bamcp: threads must be an integer, >= 1 and <= 256 \(or auto\)"):
            make_agent_config(f"bamcp:threads={bad}")


def test_more_threads_than_simulations():
    _, info = _search("bamcp:sims=3,threads=8")
    assert info["threads"] == 3 and info["sims"] == 3


def test_jit_and_no_jit_agree_with_threads():
    """With the JIT disabled the trees take turns on NumPy's one generator, each with its own
    state: the same trees as the compiled threads."""
    code = f"""
import json
from arlkit import make_problem, make_agent_config
task = make_problem({_ENV!r}, episodes={_EPISODES}).task()
agent = make_agent_config("bamcp++:sims=300,k=3,threads=3,capacity=32").build(task, {_SEED})
agent.max_chunk = 40
d, info = agent.action_info(0, task.start_state)
print(json.dumps([list(d), [t.num_nodes for t in info["trees"]], info["root_visits"].tolist(),
                  info["root_q"].tolist()]))
"""
    results = []
    for disable in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable)
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
        assert proc.returncode == 0, proc.stderr
        results.append(json.loads(proc.stdout.strip().splitlines()[-1].replace("NaN", "null")))
    assert results[0] == results[1]


def test_bench_threads_column():
    from arlkit.bench import main_bench

    res = main_bench(sims=2000, repeats=1, nojit_sims=30, quick=True, progress=False, threads=(2,))
    assert res["threads"]["counts"] == [1, 2]
    for case in ("bandit-T30/bamcp", "bandit-T30/bamcp++"):
        row = res["threads"]["cases"][case]
        assert row["1"]["speedup"] == 1.0 and row["2"]["decision_s"] > 0
        assert 0 < row["2"]["cpu_speedup"] <= 2.5 and row["2"]["cores_busy"] > 0
    assert set(res["cases"]) == {"bandit-T30/bamcp", "bandit-T30/bamcp++"}
    machine = res["threads"]["machine"]  # the machine's own scaling, timed in the same run
    assert machine["1"]["speedup"] == 1.0 and machine["2"]["decision_s"] > 0
    assert 0 < machine["2"]["cpu_speedup"] <= 2.5 and 0 < machine["2"]["cores_busy"] <= 2.5


def test_the_machine_check_splits_the_same_work_over_the_threads():
    """:func:`arlkit.bench.machine_scaling`: bursts add up into one measurement, each thread
    works on its own buffer."""
    from arlkit.bench import machine_scaling

    state = {}
    machine_scaling((1, 2), repeats=1, work=20_000, state=state)
    first = {n: dict(v) for n, v in state["totals"].items()}
    totals = machine_scaling((1, 2), repeats=2, work=20_000, state=state)
    state["pool"].shutdown()
    for n in (1, 2):
        assert totals[n]["wall_s"] > first[n]["wall_s"] > 0
        assert totals[n]["critical_cpu_s"] <= totals[n]["cpu_s"] + 1e-9
    assert all(buf.any() for buf in state["bufs"])  # every thread's loop wrote to its own buffer


@pytest.mark.parametrize("bad", ["0", "1,x", "2,300", ""])
def test_bench_threads_bad_values_exit_2_with_one_line(bad):
    proc = subprocess.run([sys.executable, "-m", "arlkit.cli", "bench", "--threads", bad], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "--threads: must be a comma list of integers 1..256 (or auto)" in lines[0], proc.stderr


def test_the_recorder_sees_the_merged_root(tmp_path):
    pytest.importorskip("rerun")
    from arlkit.observers import Observer
    from arlkit.registry import get_registry
    from arlkit.runner import run
    from arlkit_viewer.readback import read_recording, scalar_series
    from arlkit_viewer.recorder import RerunRecorder

    class Infos(Observer):
        def __init__(self):
            self.root_q = {}

        def on_decision(self, t, state, decision, info):
            assert info["threads"] == 2 and info["tree"] is info["trees"][0]
            self.root_q[t] = info["root_q"].copy()

    problem = make_problem("bandit:trials=3")
    agent = get_registry().config("agent", "bamcp++:sims=1000,threads=2")
    infos = Infos()
    path = tmp_path / "run.rrd"
    result = run(problem, agent, seed=3, observers=[RerunRecorder(path, q_every=250), infos])
    plain = run(problem, agent, seed=3)
    assert plain.total_return == result.total_return and np.array_equal(plain.actions, result.actions)
    rows = read_recording(path)
    for i, a in ((0, 0), (0, 1), (1, 0), (1, 1)):
        name = f"{'query' if i else 'no_query'}_a{a}"
        for t, q in infos.root_q.items():
            final = [r for r in rows[f"/step/root_q/{name}"] if r.get("step") == t]
            if np.isfinite(q[i, a]):
                assert final[-1]["Scalars:scalars"][0] == q[i, a]  # the merged Q, not tree 0's
        times, values = scalar_series(rows[f"/search/visits/{name}"])
        assert len(times) > 0 and all(s % 250 == 0 or s % 1000 == 0 for s in times)


def test_ctrl_c_stops_a_parallel_search_within_a_second():
    """The trees' threads finish their current call (a fraction of a second) and the run
    exits as a one-tree run does."""
    from test_fault_interrupt import interrupt

    # 0.5 s after the first compiled call of the search returned: inside the search
    code, _, err, waited = interrupt(["run", "--env", "bandit", "--episodes", "100", "--agent",
                                      "bamcp:sims=100000000,threads=2"], after=0.5, timeout=10, wait_for="searching")
    assert code == 130 and err == "arlkit: interrupted\n", err
    assert waited < 1.0, waited


def test_the_trees_are_searched_at_the_same_time():
    """The compiled calls of the two trees overlap in time: the kernel runs without the GIL
    (were it held, tree 1's call could start only when tree 0's returned)."""
    import threading
    import time

    task = make_problem("late-fork:n=4", episodes=30).task()
    agent = make_agent_config("bamcp++:sims=40000,threads=2").build(task, 0)
    agent.action_info(0, task.start_state)  # compile or load the kernel
    calls = []
    run_kernel = agent._run

    def timed(*args):
        start = time.perf_counter()
        out = run_kernel(*args)
        calls.append((threading.get_ident(), start, time.perf_counter()))
        return out

    agent._run = timed
    agent.action_info(0, task.start_state)
    by_thread = {}
    for ident, start, end in calls:
        by_thread.setdefault(ident, []).append((start, end))
    assert len(by_thread) == 2
    first, second = by_thread.values()
    overlap = sum(max(0.0, min(e1, e2) - max(s1, s2)) for s1, e1 in first for s2, e2 in second)
    busy = min(sum(e - s for s, e in first), sum(e - s for s, e in second))
    assert overlap > 0.5 * busy, (overlap, busy)
