"""The search planners (issue 3): golden tree, known-model optimality, parts, errors."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import attrs
import networkx as nx
import numpy as np
import pytest

from arlkit import make_agent_config, make_problem, run
from arlkit.errors import SpecError
from arlkit.value_iteration import finite_horizon_q


def _search(env_problem, spec, seed=7, t=0):
    task = env_problem.task()
    agent = make_agent_config(spec).build(task, seed)
    return agent.action_info(t, task.start_state)


def test_golden_tree_bandit():
    """Regression: a fixed seed and a tiny problem give this exact tree (numba JIT mode)."""
    problem = make_problem("bandit", episodes=3)
    d, info = _search(problem, "bamcp-paper:sims=50,u=2")
    assert info["num_nodes"] == 48
    assert info["root_visits"].tolist() == [[10, 19], [8, 12]]
    np.testing.assert_allclose(info["root_q"], [[0.875, 1.2368421052631575], [0.6354166666666665, 0.9722222222222224]],
                               rtol=1e-12)
    assert tuple(d) == (False, 1)
    d, info = _search(problem, "bamcp++-paper:sims=50,u=2,k=3")
    assert info["num_nodes"] == 25
    assert info["root_visits"].tolist() == [[13, 21], [6, 7]]
    np.testing.assert_allclose(info["root_q"], [[1.1538461538461537, 1.3333333333333328], [0.625, 0.75]], rtol=1e-12)


def test_tree_invariants():
    problem = make_problem("late-fork:n=2", episodes=4)
    _, info = _search(problem, "bamcp++:sims=3000,k=5")
    tree = info["tree"]
    ar = tree.arrays
    n = tree.num_nodes
    # Every simulation passes the root; edge visits at a node never exceed its visits.
    assert ar.node_visits[0] == 3000
    assert np.all(ar.edge_visits[:n].sum(axis=(1, 2)) <= ar.node_visits[:n])
    # Children: depth is parent's + 1, and the parent's edge lists the child.
    for v in range(1, n):
        p = int(ar.node_parent[v])
        assert ar.node_depth[v] == ar.node_depth[p] + 1
        i, a = divmod(int(ar.node_edge[v]), tree.num_actions)
        assert v in tree.children(p, i, a)
        assert (ar.node_reward[v] == -1) == (i == 0)  # only a query observes the reward
    g = tree.to_networkx()
    assert g.number_of_nodes() == n and g.number_of_edges() == n - 1
    assert info["root_visits"].sum() == 3000 - 5  # the first k simulations roll out from the root


def test_known_model_picks_value_iteration_action():
    """With a point-mass prior the search must choose the optimal action and never query."""
    checked = 0
    for seed in range(12):
        base = make_problem(f"random-mdp:seed={seed},states=3,actions=3,steps=4")
        problem = attrs.evolve(base, rewards_known=True, transitions_known=True)
        q = finite_horizon_q(problem)[0, problem.start_state]
        order = np.sort(q)[::-1]
        if order[0] - order[1] < 0.1:  # too close to call with a finite search
            continue
        d, info = _search(problem, "bamcp-paper:sims=20000,u=3")
        assert not d.query
        assert d.action == int(np.argmax(q)), (seed, q, info["root_q"])
        checked += 1
    assert checked >= 5


@pytest.mark.slow  # the same searches in pure Python, in subprocesses
def test_jit_and_no_jit_agree():
    """The kernel draws only uniform numbers (beliefs are marginalised), so the compiled and
    the pure-Python runs give the same trees, for a known model and under Beta/Dirichlet priors."""
    code = """
import attrs, json
from arlkit import make_problem, make_agent_config
unknown = make_problem("random-mdp:seed=3,states=3,actions=2,steps=6")
known = attrs.evolve(unknown, rewards_known=True, transitions_known=True)
out = {}
for name, p in (("known", known), ("unknown", unknown)):
    for spec in ["bamcp-paper:sims=300,u=2", "bamcp++-paper:sims=300,u=2,k=3",
                 "bamcp++:sims=300,k=3,selection=minmax,backup=bellman,power=2,min_visits=2,decision=lcb"]:
        d, info = make_agent_config(spec).build(p.task(), 7).action_info(0, 0)
        out[name + spec] = [list(d), info["num_nodes"], info["root_visits"].tolist(), info["root_q"].tolist()]
print(json.dumps(out))
"""
    results = []
    for disable in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable)
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
        assert proc.returncode == 0, proc.stderr
        results.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert results[0] == results[1]


@pytest.mark.parametrize("a_spec, b_spec", [
    ("bamcp++:sims=2000", "bamcp:sims=2000,expansion=delayed,rollout=episodic,k=10,u_scale=depth,"
                          "learn_from=estimates"),
    ("bamcp++:sims=2000", "bamcp:sims=2000,expansion=delayed,rollout=episodic,selection=ucb,u=3,"
                          "u_scale=depth,backup=mean,learn_from=estimates"),
    # the preset's defaults for its parts' keys give way to the spec's
    ("bamcp++:sims=2000,u_scale=none,learn_from=queries", "bamcp++-paper:sims=2000"),
    ("bamcp++-paper:sims=2000,u=4", "bamcp-paper:sims=2000,u=4,expansion=delayed,rollout=episodic,k=10"),
])
def test_preset_equals_named_parts(a_spec, b_spec):
    problem = make_problem("bandit", episodes=5)
    _, a = _search(problem, a_spec)
    _, b = _search(problem, b_spec)
    np.testing.assert_array_equal(a["root_visits"], b["root_visits"])
    np.testing.assert_array_equal(a["root_q"], b["root_q"])


@pytest.mark.parametrize("preset, parts", [
    ("bamcp-paper", "bamcp:expansion=immediate,rollout=q-learner,selection=ucb,backup=mean"),
    ("bamcp++-paper", "bamcp:expansion=delayed,rollout=episodic,k=10,selection=ucb,backup=mean"),
])
def test_paper_presets_are_the_papers_parts(preset, parts):
    from arlkit import get_registry

    slots = {s.key: s.default for s in get_registry().get("agent", preset).config.part_slots}
    assert slots["selection"] == "ucb" and slots["backup"] == "mean"  # named, not inherited
    problem = make_problem("bandit", episodes=5)
    _, a = _search(problem, f"{preset}:sims=2000,u=4")
    _, b = _search(problem, f"{parts},sims=2000,u=4")
    np.testing.assert_array_equal(a["root_visits"], b["root_visits"])
    np.testing.assert_array_equal(a["root_q"], b["root_q"])


def test_capacity_doubling_does_not_change_the_search():
    problem = make_problem("bandit", episodes=6)
    _, small = _search(problem, "bamcp:sims=3000,capacity=2")
    _, large = _search(problem, "bamcp:sims=3000,capacity=100000")
    assert small["tree"].capacity >= small["num_nodes"]
    np.testing.assert_array_equal(small["root_q"], large["root_q"])
    assert small["num_nodes"] == large["num_nodes"]


def test_node_bound_stops_the_search_early():
    problem = make_problem("bandit", episodes=10)
    d, info = _search(problem, "bamcp:sims=5000,max_nodes=64,capacity=16")
    assert info["stopped_early"] and info["num_nodes"] == 64 and info["sims"] < 5000
    assert 0 <= d.action < 2


def test_regular_rl_never_queries():
    problem = make_problem("double-loop:l=2,steps=30")
    res = run(problem, make_agent_config("bamcp:sims=500"), seed=1)
    assert res.queries == 0 and res.total_return == res.earned


@pytest.mark.parametrize("spec, needle", [
    ("bamcp:sims=0", "sims"),
    ("bamcp++:k=0", "k"),
    ("bamcp:rollout=nosuch", "known rollouts"),
    ("bamcp:temperature=-1", "temperature"),
    ("bamcp:zzz=1", "accepted keys"),
    ("bamcp++-paper:u=-2", "u"),
])
def test_bad_planner_specs(spec, needle):
    with pytest.raises(SpecError, match=needle):
        make_agent_config(spec)


@pytest.mark.slow  # statistical: 3 seeds of 150 steps at 20,000 simulations
def test_bamcp_pp_queries_at_the_late_fork_not_the_unavoidable_steps():
    """Unavoidable actions are never worth a query; the fork is (Late Fork, known transitions).
    Measured over 6 seeds: 27 of 28 queries were at the fork, at least 2 per run. Before the
    Rao-Blackwellised backups, 1 in 2 queries was at an unavoidable state, so the bound
    below (80 %) separates the two."""
    problem = make_problem("late-fork:n=2", episodes=30)
    fork = problem.num_states - 1
    at_fork = elsewhere = 0
    for seed in range(3):
        res = run(problem, make_agent_config("bamcp++-paper:sims=20000,u=20"), seed=seed)
        queried_states = res.states[res.queried]
        assert (queried_states == fork).sum() >= 1
        at_fork += int((queried_states == fork).sum())
        elsewhere += int((queried_states != fork).sum())
    assert at_fork / (at_fork + elsewhere) >= 0.8, (at_fork, elsewhere)


def test_marginalised_transitions_match_the_dirichlet_predictive():
    """Two draws from one (s, a) within a simulation follow the Dirichlet-multinomial law
    P(i, j) = c_i (c_j + [i == j]) / (C (C + 1)), as drawing the row and then two next states
    would; a new simulation starts afresh."""
    import numba

    from arlkit.search import kernel as K

    S = 3
    counts = np.zeros((1, 1, S))
    counts[0, 0] = [0.5, 2.0, 1.5]
    belief = K.BeliefArrays(
        K.BetaRewardArrays(np.ones((1, 1)), np.ones((1, 1)), np.ones((1, 1), dtype=np.bool_), np.zeros((1, 1)),
                           np.ones((1, 1)), np.zeros((1, 1))),
        K.TransitionArrays(counts, np.zeros((1, 1), dtype=np.bool_), np.zeros((1, 1, S)), counts.sum(-1)))
    settings = K.SearchSettings(0, 1000, 1000, 1.0, 0.5, False, 0, 1000, np.ones(1, dtype=np.int64), False)
    from arlkit.search.belief_model import sim_step

    @numba.njit
    def pairs(n, belief, settings):
        model = K.ModelScratch(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1), dtype=np.int64),
                               np.zeros((1, 1, 3)), np.zeros((1, 1), dtype=np.int64), np.zeros((1, 1)))
        out = np.zeros((3, 3))
        for k in range(n):
            _, i, _ = sim_step(0, 0, k + 1, belief, model, settings, False, False)
            _, j, _ = sim_step(0, 0, k + 1, belief, model, settings, False, False)
            out[i, j] += 1
        return out / n

    K.seed_rng(3)
    n = 200_000
    freq = pairs(n, belief, settings)
    c = counts[0, 0]
    C = c.sum()
    expected = c[:, None] * (c[None, :] + np.eye(S)) / (C * (C + 1))
    se = np.sqrt(expected * (1 - expected) / n)
    assert np.all(np.abs(freq - expected) < 5 * se), (freq, expected)


def test_the_in_place_draw_is_numpys_stream_number_for_number():
    # arlkit.search.rng.uniform draws in place from the state np.random.random() uses: mixed
    # with it in one loop, the numbers are those of np.random.random() alone, in order.
    import numba

    from arlkit.search import kernel as K
    from arlkit.search.rng import uniform

    @numba.njit
    def mixed(n):
        out = np.empty(n)
        for k in range(n):
            out[k] = uniform() if k % 3 else np.random.random()
        return out

    @numba.njit
    def plain(n):
        out = np.empty(n)
        for k in range(n):
            out[k] = np.random.random()
        return out

    n = 2000  # past MT19937's 624-word refill, three times
    K.seed_rng(5)
    got = mixed(n)
    K.seed_rng(5)
    want = plain(n)
    np.testing.assert_array_equal(got, want)
    assert 0.0 <= got.min() and got.max() < 1.0 and len(set(got.tolist())) == n


def test_tree_reuse_starts_from_the_outcomes_subtree():
    problem = make_problem("late-fork:n=2", episodes=5)
    task = problem.task()
    agent = make_agent_config("bamcp++-paper:sims=3000,u=20,reuse=true").build(task, 0)
    d, info = agent.action_info(0, 0)
    old = info["tree"]
    (child,) = old.children(0, int(d.query), d.action)  # state 0 -> 1 is deterministic
    observed = 0.0 if d.query else None
    agent.observe(0, 0, d, observed, 1, False)
    d2, info2 = agent.action_info(1, 1)
    new = info2["tree"]
    # The subtree below the child, renumbered: same size, and its statistics carried over.
    sub = [child]
    for v in sub:
        for i in range(2):
            for a in range(task.max_actions):
                sub.extend(old.children(v, i, a))
    assert info2["reused_nodes"] == len(sub) - 1
    assert new.arrays.node_visits[0] == old.arrays.node_visits[child] + 3000
    # extract_subtree copies exactly that subtree: same nodes (depth shifted), same edges.
    from arlkit.search.kernel import extract_subtree
    from arlkit.search.tree import SearchTree

    copy = SearchTree(task.max_actions, capacity=old.capacity)
    assert extract_subtree(old.arrays, child, copy.arrays) == len(sub)
    ar, cr = old.arrays, copy.arrays
    before = sorted((int(ar.node_depth[v]) - 1, int(ar.node_state[v]), int(ar.node_visits[v]),
                     float(ar.node_value[v])) for v in sub)
    after = sorted((int(cr.node_depth[k]), int(cr.node_state[k]), int(cr.node_visits[k]), float(cr.node_value[k]))
                   for k in range(len(sub)))
    assert before == after
    g = copy.to_networkx()
    assert g.number_of_edges() == len(sub) - 1 and nx.is_tree(g)
    # without reuse the next search starts empty
    plain = make_agent_config("bamcp++-paper:sims=3000,u=20").build(task, 0)
    d, _ = plain.action_info(0, 0)
    plain.observe(0, 0, d, 0.0 if d.query else None, 1, False)
    assert plain.action_info(1, 1)[1]["reused_nodes"] == 0


def test_tree_reuse_keeps_the_known_model_optimum():
    base = make_problem("random-mdp:seed=4,states=3,actions=3,steps=4")
    problem = attrs.evolve(base, rewards_known=True, transitions_known=True)
    q = finite_horizon_q(problem)
    res = run(problem, make_agent_config("bamcp-paper:sims=20000,u=3,reuse=true"), seed=0)
    assert res.queries == 0
    for t in range(problem.horizon):
        qt = q[t, res.states[t]]
        gap = np.sort(qt)[::-1]
        if gap[0] - gap[1] > 0.1:
            assert res.actions[t] == int(np.argmax(qt)), (t, qt)


# --- chunked search, Ctrl-C, bounds, and the kernel cache ---------------------------------------------
@pytest.mark.parametrize("spec", [
    "bamcp++:sims=3000,k=3",
    "bamcp:sims=3000,selection=minmax,range=depth,backup=bellman,min_visits=3",
])
def test_chunking_does_not_change_the_tree(spec):
    """One compiled call or a hundred: the same seed gives the same tree (the simulations draw
    from the kernel's RNG in order, and the selection statistics persist across chunks)."""
    problem = make_problem("late-fork:n=2,transitions=unknown", episodes=4)
    task = problem.task()
    whole = make_agent_config(spec).build(task, 3)
    whole._chunk = 10**8
    _, one = whole.action_info(0, 0)
    pieces = make_agent_config(spec).build(task, 3)
    pieces.max_chunk = 16
    _, many = pieces.action_info(0, 0)
    assert one["chunks"] == 1 and many["chunks"] >= 3000 // 16
    n = one["num_nodes"]
    assert many["num_nodes"] == n and many["transitions"] == one["transitions"]
    for field in one["tree"].arrays._fields[:-1]:
        np.testing.assert_array_equal(getattr(one["tree"].arrays, field)[:n], getattr(many["tree"].arrays, field)[:n],
                                      err_msg=field)


def test_chunks_adapt_to_a_bounded_wall_time():
    problem = make_problem("bandit", episodes=30)
    agent = make_agent_config("bamcp:sims=200000").build(problem.task(), 0)
    _, info = agent.action_info(0, 0)
    # About 0.1 s a call: a 200,000-simulation search at several hundred thousand a second
    # takes a few calls, not one (which would hide Ctrl-C) and not thousands.
    assert 2 <= info["chunks"] <= 60, info["chunks"]
    assert info["search_s"] / info["chunks"] < 0.5


def test_sims_has_an_upper_bound_that_says_why():
    with pytest.raises(SpecError, match=r"sims must be an integer, >= 1 and <= 100000000 \(more would take minutes "
                                        r"to hours per real step\), got 1000000000"):
        make_agent_config("bamcp:sims=1000000000")


@pytest.mark.slow  # a CLI subprocess and a signal
def test_ctrl_c_stops_a_long_search_within_a_second():
    from test_fault_interrupt import interrupt

    # 0.5 s after the first compiled call of the search returned: inside the search (10^8
    # simulations 100 steps deep: hours on any machine)
    code, _, err, waited = interrupt(["run", "--env", "bandit", "--episodes", "100", "--agent",
                                      "bamcp:sims=100000000"], after=0.5, timeout=10, wait_for="searching")
    assert code == 130 and err == "arlkit: interrupted\n", err
    assert waited < 1.0, waited


def _private_kernel_cache(monkeypatch, tmp_path):
    """Point the composed-kernel cache at ``tmp_path`` with copies of the kernels this process
    loaded (and numba's machine code for them, times kept, so nothing compiles again): a test
    that damages cached files then damages only its own, never those that tests running in
    parallel read."""
    import shutil

    from arlkit.search import composed

    shared = composed.cache_dir()
    monkeypatch.setenv("ARLKIT_CACHE_DIR", str(tmp_path))
    private = composed.cache_dir()
    (private / "__pycache__").mkdir(parents=True)
    for name in [n for n in sys.modules if n.startswith("arlkit_kernel_")]:
        source = Path(getattr(sys.modules[name], "__file__", None) or "")
        if source.parent == shared and source.exists():
            shutil.copy2(source, private / source.name)
            for cached in (shared / "__pycache__").glob(f"{name}.*"):
                shutil.copy2(cached, private / "__pycache__" / cached.name)
    monkeypatch.setattr(composed, "_loaded", {})
    return private


def test_a_corrupted_cached_kernel_is_regenerated(monkeypatch, tmp_path):
    from arlkit.search import composed

    problem = make_problem("bandit", episodes=3)
    task = problem.task()
    _, want = make_agent_config("bamcp:sims=200").build(task, 1).action_info(0, 0)
    _private_kernel_cache(monkeypatch, tmp_path)
    files = {p: p.read_text() for p in composed.cache_dir().glob("arlkit_kernel_*.py")}
    assert files
    for damage in ("def composed(:\n", "", "\x00\x01garbage"):
        for path in files:
            path.write_text(damage)
        composed._loaded.clear()
        _, got = make_agent_config("bamcp:sims=200").build(task, 1).action_info(0, 0)
        np.testing.assert_array_equal(got["root_q"], want["root_q"])
        assert got["num_nodes"] == want["num_nodes"]
    rewritten = [p for p, text in files.items() if p.read_text() == text]
    assert rewritten  # the one this planner used is back, byte for byte
    for path in rewritten:
        header, body = path.read_text().split("\n", 1)
        assert header == "# sha256 " + hashlib.sha256(body.encode()).hexdigest()
    for path, text in files.items():  # leave the other cached files as they were
        path.write_text(text)


def test_a_kernel_with_a_part_compiled_in_memory_is_compiled_once_per_process():
    # A part that is not importable by name (defined in a notebook or a closure) cannot use the
    # on-disk cache; building a second agent with the same part functions must still not
    # compile the search again (several seconds each time).
    import numba

    from arlkit.search import composed

    kernels = make_agent_config("bamcp:sims=50").build(make_problem("bandit").task(), 0).kernels
    local_select = numba.njit(kernels.select.py_func)  # the same code, not importable by its name
    assert composed._importable(local_select) is None
    in_memory = kernels._replace(select=local_select)
    first = composed.composed_kernel(in_memory)
    assert composed.composed_kernel(in_memory) is first
    assert composed.composed_kernel(in_memory, debug=True) is not first
    other = kernels._replace(select=numba.njit(kernels.select.py_func))  # a redefinition: compiled anew
    assert composed.composed_kernel(other) is not first
    assert composed.composed_kernel(kernels) is not first  # the importable parts: the on-disk cache's


def test_every_bench_case_stays_under_200_bytes_per_node():
    from arlkit.bench import CASES
    from arlkit.search.tree import SearchTree, bytes_per_node

    for _, env, episodes, steps in CASES:
        task = make_problem(env, episodes=episodes, steps=steps).task()
        assert bytes_per_node(task.max_actions) < 200, env
        tree = SearchTree(task.max_actions, capacity=1000)
        assert tree.nbytes <= 1000 * bytes_per_node(task.max_actions) + 8


def test_a_tree_too_big_for_memory_is_refused_before_it_is_allocated():
    from arlkit.errors import ConfigError
    from arlkit.search.tree import SearchTree

    with pytest.raises(ConfigError, match=r"edge arrays .* would take 6.55 GB"):
        SearchTree(100_000, capacity=4096)


@pytest.mark.parametrize("categorical", [False, True])
def test_precomputed_mean_rewards_are_what_the_kernel_would_compute(categorical):
    """An unobserved step of a pair the simulation has not observed reads
    the reward arrays' ``mean_reward`` instead of computing the predictive mean; the shortcut must
    not change a bit. Against the kernel's own long path (the pair stamped for this
    simulation with no draws yet), on random beliefs, every pair, known ones included."""
    import numba

    from arlkit.search import belief_model as BM
    from arlkit.search import kernel as K

    rng = np.random.default_rng(7)
    S, A, L = 4, 3, 3
    known = rng.random((S, A)) < 0.3
    if categorical:
        levels = np.broadcast_to(np.array([-10.0, 0.0, 20.0]), (S, A, L)).copy()
        counts = rng.gamma(0.5, 1.0, (S, A, L)) + 1e-3
        probs = counts / counts.sum(-1, keepdims=True)
        counts = np.where(known[..., None], probs, counts)
        total = np.where(known, 1.0, counts.sum(-1))
        rewards = K.CategoricalRewardArrays(levels, counts, total, known, None)
        step = BM.sim_step_levels
    else:
        rewards = K.BetaRewardArrays(rng.gamma(0.5, 1.0, (S, A)) + 1e-3, rng.gamma(0.5, 1.0, (S, A)) + 1e-3, known,
                                     rng.random((S, A)), rng.random((S, A)) * 3, None)
        step = BM.sim_step
    rewards = rewards._replace(mean_reward=K.mean_rewards(rewards))
    trans = np.ones((S, A, 1))
    belief = K.BeliefArrays(rewards, K.TransitionArrays(trans, np.ones((S, A), dtype=np.bool_), trans,
                                                        trans.sum(-1)))
    settings = K.SearchSettings(0, 100, 100, 1.0, 0.5, False, 0, 100, np.full(S, A, dtype=np.int64), False)

    @numba.njit
    def both(belief, settings, model):
        fresh = np.zeros((S, A))
        stamped = np.zeros((S, A))
        for s in range(S):
            for a in range(A):
                fresh[s, a] = step(s, a, 1, belief, model, settings, False, False)[0]
                model.reward_stamp[s, a] = 2  # simulation 2 has "observed" the pair, with no draws
                stamped[s, a] = step(s, a, 2, belief, model, settings, False, False)[0]
        return fresh, stamped

    fresh, stamped = both(belief, settings, K.new_model_scratch(S, A, L if categorical else 0))
    unknown = ~known
    assert np.array_equal(fresh[unknown], stamped[unknown])  # bit for bit
    assert np.array_equal(fresh, rewards.mean_reward)
    assert len(np.unique(fresh)) > S  # the pairs differ: the test can tell them apart


@pytest.mark.slow  # statistical: 40 seeds
def test_the_first_query_on_early_fork_is_a_fair_coin_between_the_fork_actions():
    """Under the generating prior Early Fork's two fork actions are exchangeable, so the planner's
    first decision must not favour one by construction (a tie broken by index would). README's
    Table 1 account of the untuned bamcp++ rests on it. 40 fixed seeds at 5,000 simulations
    gave 24 against 16; a fair coin falls outside 10-30 of 40 with probability 0.0007."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from first_query import first_decisions

    counts = first_decisions("early-fork:n=5,transitions=unknown,transition_alpha=0.2,rewards=scaled", "bamcp++:sims=5000",
                             range(40))
    on_action_0 = sum(n for (_, action), n in counts.items() if action == 0)
    assert 10 <= on_action_0 <= 30, counts
