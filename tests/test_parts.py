"""Unit tests of every built-in part kernel (rollouts, selection rules, backups, expansions) on
hand-made inputs, the Bellman backup against value iteration, and parts given context."""

from __future__ import annotations

import math

import attrs
import numpy as np
import pytest

from arlkit import ARLProblem, component, get_registry, hookimpl, make_agent_config, make_problem
from arlkit.errors import ArlkitError
from arlkit.registry import reset_registry
from arlkit.search import kernel as K
from arlkit.search import parts as P
from arlkit.search.tree import SearchTree
from arlkit.value_iteration import finite_horizon_q


@pytest.fixture(scope="module", autouse=True)
def _forget_the_test_plugins():
    """The test parts this file registers are gone for the files that run after it in the same
    process (an xdist worker runs several): a registry with them fingerprints its code
    differently from a CLI subprocess, and a resumed experiment would refuse the mix."""
    yield
    reset_registry()


def _freq_close(counts, probs, n):
    """Multinomial frequencies within 5 standard errors of ``probs`` (fixed seeds: a false
    alarm has probability below 1e-5 per cell)."""
    freq = counts / n
    se = np.sqrt(probs * (1 - probs) / n)
    assert np.all(np.abs(freq - probs) <= 5 * se + 1e-12), (freq, probs)


def _softmax(q, temp):
    e = np.exp((q - q.max()) / temp)
    return e / e.sum()


# --- rollout kernels ------------------------------------------------------------------------------
@pytest.mark.parametrize("choose", [P.softmax_choose, P.cached_softmax_choose])
def test_softmax_rollout_frequencies_match_the_closed_form(choose):
    q = np.array([0.0, 0.3, -0.2, 5.0])  # the last entry is padding: the state has 3 actions
    ws = np.zeros((3, 2, 4))
    params = P.slot_vector(P.RolloutSlot, temperature=0.25, learning_rate=0.0, discount=1.0)
    P.episodic_begin(ws, np.array([np.zeros(4), q]), params)
    K.seed_rng(1)
    n = 60_000
    counts = np.zeros(3)
    for k in range(n):
        if k % 2:
            ws[2, 1, 0] = -1.0  # half the draws recompute the cached row (as after a Q update)
        counts[choose(ws, params, 1, 3)] += 1
    _freq_close(counts, _softmax(q[:3], 0.25), n)


@pytest.mark.parametrize("num_actions", [2, 3])
@pytest.mark.parametrize("learn_every", [1, 7])
def test_cached_softmax_draws_exactly_what_the_uncached_one_draws(num_actions, learn_every):
    """Same seed, same Q_pi updates: the cached rollout draws the identical sequence (with
    three actions the cumulative sums are formed in the same order; with two the shortcut
    decides only where the draw is certain), so BAMCP++'s trees are unchanged."""
    A = num_actions
    params = P.slot_vector(P.RolloutSlot, temperature=0.1, learning_rate=0.3, discount=0.95)
    draws = []
    for choose, learn in ((P.softmax_choose, P.q_learn), (P.cached_softmax_choose, P.cached_q_learn)):
        ws = np.zeros((3, 3, A))
        q_m = np.random.default_rng(5).normal(size=(3, A)) * 0.2
        K.seed_rng(4)
        seq = []
        for k in range(3000):
            if k % 500 == 0:  # a new simulation: Q_pi starts again from Q_M
                P.episodic_begin(ws, q_m, params)
            s = k % 3
            a = choose(ws, params, s, A)
            seq.append(a)
            if k % learn_every == 0:
                learn(ws, params, s, a, float(k % 2), (s + 1) % 3, False, A)
        draws.append(seq)
    assert draws[0] == draws[1]
    assert len(set(draws[0])) == A  # every action drawn: the test can tell them apart


@pytest.mark.parametrize("temperature", [0.1, 1.0, 1e-3])
def test_two_action_shortcut_draws_what_the_reference_draws_at_every_gap(temperature):
    """The two-action path skips the exp where the draw is certain; at ties, gaps of a few
    ulps, gaps where the worse action is almost never drawn and gaps where it underflows,
    with either action the better, it must draw what :func:`softmax_choose` draws from the
    same uniform number."""
    params = P.slot_vector(P.RolloutSlot, temperature=temperature, learning_rate=0.0, discount=1.0)
    gaps = [0.0, 5e-324, 1e-300, 2.2e-16, 1e-12, 1e-6, 0.01, 0.1, 0.5, 1.0, 3.0, 10.0, 40.0, 1e3, 1e300]
    rows = [(b, b + g) for b in (0.0, -2.5, 7.0) for g in gaps] + [(b + g, b) for b in (0.0, -2.5, 7.0) for g in gaps]
    for q0, q1 in rows:
        ws = np.zeros((3, 1, 2))
        ws[0, 0] = (q0, q1)
        picks = []
        for choose in (P.softmax_choose, P.cached_softmax_choose):
            K.seed_rng(11)
            picks.append([choose(ws, params, 0, 2) for _ in range(400)])
        assert picks[0] == picks[1], (q0, q1)


@pytest.mark.parametrize("temperature", [0.1, 1.0, 1e-3])
@pytest.mark.parametrize("num_actions", [3, 4])
def test_certain_best_shortcut_draws_what_the_reference_draws_at_every_gap(temperature, num_actions):
    """With three or more actions a stale row is not recomputed when the draw is certain to
    pick the best action; with the best action in every position, ties and gaps from a few
    ulps to underflow, the draw must be what :func:`softmax_choose` draws from the same
    uniform number (the row made stale before every draw, so the shortcut is tried each time)."""
    params = P.slot_vector(P.RolloutSlot, temperature=temperature, learning_rate=0.0, discount=1.0)
    gaps = [0.0, 5e-324, 2.2e-16, 1e-12, 1e-6, 0.01, 0.1, 0.5, 1.0, 3.0, 10.0, 40.0, 1e3, 1e300]
    rng = np.random.default_rng(3)
    rows = []
    for best in range(num_actions):
        for g in gaps:
            for base in (0.0, -2.5, 7.0):
                others = base - np.array([g, g / 2, 2 * g, 0.0])[:num_actions - 1]
                rows.append(np.insert(others, best, base))
                rows.append(np.insert(base - rng.choice(gaps, num_actions - 1), best, base))
    taken = 0
    for q in rows:
        ws = np.zeros((3, 1, num_actions))
        ws[0, 0] = q
        ws[2, 0, 1] = 1.0  # the generation: the row is valid only if ws[2, 0, 0] equals it
        picks = []
        for choose in (P.softmax_choose, P.cached_softmax_choose):
            K.seed_rng(11)
            seq = []
            for _ in range(200):
                ws[2, 0, 0] = -1.0
                seq.append(choose(ws, params, 0, num_actions))
            picks.append(seq)
        assert picks[0] == picks[1], q
        taken += len(set(picks[0])) > 1
    assert taken > len(rows) // 10  # enough rows where the draw is not always the best one


def test_q_learning_update():
    params = P.slot_vector(P.RolloutSlot, temperature=0.1, learning_rate=0.3, discount=0.9)
    ws = np.zeros((3, 2, 3))
    ws[0] = [[0.5, 0.25, 0.0], [1.0, 2.0, 9.0]]  # state 1 has 2 actions: the 9.0 is padding
    ws[2, :, 0] = ws[2, 0, 1] = 5.0  # both rows cached in generation 5
    P.cached_q_learn(ws, params, 0, 1, 1.0, 1, False, 2)
    assert ws[0, 0, 1] == pytest.approx(0.25 + 0.3 * (1.0 + 0.9 * 2.0 - 0.25), abs=1e-15)
    assert ws[2, 0, 0] == -1.0 and ws[2, 1, 0] == 5.0  # only the updated state's softmax row is stale
    P.q_learn(ws, params, 0, 0, 1.0, 1, True, 2)  # terminal: no bootstrap
    assert ws[0, 0, 0] == pytest.approx(0.5 + 0.3 * (1.0 - 0.5), abs=1e-15)
    P.episodic_begin(ws, np.full((2, 3), 7.0), params)
    assert np.all(ws[0] == 7.0) and ws[2, 0, 1] == 6.0  # a new generation: every cached row is stale


def test_prepared_softmax_samples_the_softmax_of_q_m():
    qm = np.array([[0.1, 0.4, 3.0], [0.0, 0.0, 0.0]])  # state 0 has 2 actions: 3.0 is padding
    ws = np.zeros((1, 2, 3))
    params = P.slot_vector(P.RolloutSlot, temperature=0.2, learning_rate=0.0, discount=1.0)
    P.softmax_prepare(ws, qm, params)
    K.seed_rng(2)
    n = 40_000
    counts = np.zeros(2)
    for _ in range(n):
        counts[P.sample_prepared(ws, params, 0, 2)] += 1
    _freq_close(counts, _softmax(qm[0, :2], 0.2), n)


# --- selection rules on hand-made nodes -------------------------------------------------------------
def _node(visits, q, node_visits=None):
    """A one-node tree whose root has edge visits and Q ``[2, A]``."""
    visits, q = np.asarray(visits), np.asarray(q, dtype=float)
    tree = SearchTree(visits.shape[1], capacity=4)
    K.new_root(tree.arrays, 0)
    tree.arrays.edge_visits[0] = visits
    tree.arrays.edge_q[0] = q
    tree.arrays.node_visits[0] = visits.sum() if node_visits is None else node_visits
    return tree


def _ucb_argmax(tree, u, i_lo=0, i_hi=2, lo=0.0, width=1.0):
    ar = tree.arrays
    best, arg = -np.inf, None
    for i in range(i_lo, i_hi):
        for a in range(tree.num_actions):
            v = (ar.edge_q[0, i, a] - lo) / width + u * math.sqrt(math.log(ar.node_visits[0]) / ar.edge_visits[0, i, a])
            if v > best:
                best, arg = v, (i, a)
    return arg


def test_ucb_tries_untried_pairs_first_uniformly():
    tree = _node([[10, 0], [3, 0]], [[1.0, 0.0], [0.5, 0.0]])
    stats = np.zeros((5, 4))
    params = P.slot_vector(P.UCBSlot, u=1.0, by_depth=0.0)
    K.seed_rng(0)
    n = 20_000
    counts = {(0, 1): 0, (1, 1): 0}
    for _ in range(n):
        counts[tuple(P.ucb_select(tree.arrays, 0, 0, 4, 2, 0, 2, stats, params))] += 1
    _freq_close(np.array(list(counts.values())), np.array([0.5, 0.5]), n)
    # With only the non-query edges open, the untried non-query one.
    assert tuple(P.ucb_select(tree.arrays, 0, 0, 4, 2, 0, 1, stats, params)) == (0, 1)


def test_ucb_picks_the_argmax_of_q_plus_the_bonus():
    tree = _node([[10, 5], [3, 2]], [[1.0, 0.8], [0.5, 0.2]])
    stats = np.zeros((5, 4))
    for u in (0.0, 0.3, 1.0, 3.0):
        want = _ucb_argmax(tree, u)
        got = tuple(P.ucb_select(tree.arrays, 0, 0, 4, 2, 0, 2, stats, P.slot_vector(P.UCBSlot, u=u, by_depth=0.0)))
        assert got == want, u
    assert _ucb_argmax(tree, 3.0) != _ucb_argmax(tree, 0.0)  # the bonus matters in this node
    # u_scale=depth: at depth 3 of 4 the constant is u / 4.
    got = tuple(P.ucb_select(tree.arrays, 0, 3, 4, 2, 0, 2, stats, P.slot_vector(P.UCBSlot, u=3.0, by_depth=1.0)))
    assert got == _ucb_argmax(tree, 0.75)
    assert tuple(P.ucb_select(tree.arrays, 0, 0, 4, 2, 1, 2, stats,
                              P.slot_vector(P.UCBSlot, u=3.0, by_depth=0.0))) == _ucb_argmax(tree, 3.0, i_lo=1)


@pytest.mark.parametrize("scope", list(P.MinMaxRange))
def test_minmax_selection_is_scale_free(scope):
    """The same node with every Q transformed by ``a * Q + b`` (a > 0) gets the same choice."""
    rng = np.random.default_rng(3)
    for trial in range(30):
        visits = rng.integers(1, 40, size=(2, 3))
        q = rng.normal(size=(2, 3))
        choices = []
        for scale, shift in ((1.0, 0.0), (40.0, -7.0), (1e-3, 2.0)):
            tree = _node(visits, scale * q + shift)
            tree.arrays.node_value[0] = scale * q.mean() + shift
            stats = np.zeros((3, 4))
            params = P.slot_vector(P.MinMaxSlot, u=0.7, range=float(scope))
            choices.append(tuple(P.minmax_select(tree.arrays, 0, 1, 2, 3, 0, 2, stats, params)))
        assert len(set(choices)) == 1, (trial, choices)
        if scope == P.MinMaxRange.SIBLINGS:
            lo = min(q.min(), q.mean())
            width = max(q.max(), q.mean()) - lo
            assert np.all(stats == 0.0)
        else:
            row = 1 if scope == P.MinMaxRange.DEPTH else 0
            lo, width = q.min() * 1e-3 + 2.0, (q.max() - q.min()) * 1e-3
            assert stats[row, 0] == 1.0 and stats[row, 1] == pytest.approx(lo)
            lo, width = q.min(), q.max() - q.min()
        assert choices[0] == _ucb_argmax(_node(visits, q), 0.7, lo=lo, width=width)


def test_minmax_depth_range_remembers_what_it_saw():
    stats = np.zeros((3, 4))
    params = P.slot_vector(P.MinMaxSlot, u=0.5, range=float(P.MinMaxRange.DEPTH))
    P.minmax_select(_node([[5, 5], [5, 5]], [[1.0, 2.0], [3.0, 4.0]]).arrays, 0, 2, 2, 2, 0, 2, stats, params)
    P.minmax_select(_node([[5, 5], [5, 5]], [[0.0, 2.0], [2.5, 3.0]]).arrays, 0, 2, 2, 2, 0, 2, stats, params)
    assert stats[2].tolist() == [1.0, 0.0, 4.0, 0.0] and np.all(stats[:2] == 0.0)


# --- backups on hand-made paths --------------------------------------------------------------------
def _chain_tree():
    """Root 0 --(query, 0)--> 1 --(no query, 1)--> 2, A = 2."""
    tree = SearchTree(2, capacity=8)
    ar = tree.arrays
    K.new_root(ar, 0)
    for parent, edge, bit, net in ((0, 2, 1, 0.5), (1, 1, -1, -0.2)):
        c = K._new_node(ar, 0, parent + 1, parent, edge, bit, net)
        i, a = divmod(edge, 2)
        ar.edge_child[parent, i, a] = c
        ar.node_children[parent] += 1
    path = K.new_path_scratch(2)._replace(node=np.array([0, 1, 2], np.int32), edge=np.array([2, 1, 0], np.int32),
                                          net=np.array([0.5, -0.2, 0.0]))
    return tree, path


def test_mean_backup_averages_the_returns_on_the_path():
    tree, path = _chain_tree()
    ar = tree.arrays
    gamma = 0.9
    leaves = [2.0, -1.0, 0.5, 3.0]
    for g in leaves:
        P.mean_backup(ar, path, 2, g, gamma, np.zeros(1))
    leaves = np.array(leaves)
    g1 = -0.2 + gamma * leaves
    g0 = 0.5 + gamma * g1
    assert ar.node_visits[:3].tolist() == [4, 4, 4]
    assert ar.edge_visits[0, 1, 0] == 4 and ar.edge_visits[1, 0, 1] == 4 and ar.edge_visits[:3].sum() == 8
    np.testing.assert_allclose([ar.node_value[2], ar.node_value[1], ar.node_value[0]],
                               [leaves.mean(), g1.mean(), g0.mean()], rtol=1e-14)
    np.testing.assert_allclose([ar.edge_q[1, 0, 1], ar.edge_q[0, 1, 0]], [g1.mean(), g0.mean()], rtol=1e-14)
    # edge_m2 is the sum of squared deviations (float32), so the SE is the SE of the mean.
    np.testing.assert_allclose([ar.edge_m2[1, 0, 1], ar.edge_m2[0, 1, 0]],
                               [((g1 - g1.mean()) ** 2).sum(), ((g0 - g0.mean()) ** 2).sum()], rtol=1e-6)
    se = tree.root_q_se()
    assert se[1, 0] == pytest.approx(g0.std(ddof=1) / 2.0, rel=1e-6) and np.isnan(se[0, 0])


def bellman_reference(tree, gamma, power=np.inf, min_visits=1):
    """Every edge's Bellman Q recomputed from scratch, bottom up over the final tree: an edge
    is the visit-weighted mean over its children of net + gamma V(child); a node's V is the
    shifted power mean of its edges with >= min_visits visits, else its mean return."""
    ar = tree.arrays
    n, A = tree.num_nodes, tree.num_actions
    q = np.zeros((n, 2, A))
    v = np.zeros(n)
    for node in sorted(range(n), key=lambda x: -int(ar.node_depth[x])):
        for i in range(2):
            for a in range(A):
                kids = tree.children(node, i, a)
                if kids:
                    w = np.array([ar.node_visits[c] for c in kids], dtype=float)
                    q[node, i, a] = (w * np.array([ar.node_net[c] + gamma * v[c] for c in kids])).sum() / w.sum()
        ok = ar.edge_visits[node] >= max(1, min_visits)
        if not ok.any():
            v[node] = ar.node_value[node]
        elif power == np.inf:
            v[node] = q[node][ok].max()
        else:
            qs, ws = q[node][ok], ar.edge_visits[node][ok].astype(float)
            lo = qs.min()
            v[node] = lo + ((ws / ws.sum()) * (qs - lo) ** power).sum() ** (1.0 / power)
    return q, v


def test_bellman_backup_on_a_hand_made_path():
    tree, path = _chain_tree()
    ar = tree.arrays
    gamma = 0.9
    for g in (2.0, -1.0, 0.5):
        P.bellman_backup(ar, path, 2, g, gamma, P.slot_vector(P.BellmanSlot, power=np.inf, min_visits=1))
    # The leaf keeps its mean return 0.5; each edge is net + gamma * V(child); V = its one edge's Q.
    assert ar.node_value[2] == pytest.approx(0.5)
    assert ar.edge_q[1, 0, 1] == pytest.approx(-0.2 + gamma * 0.5)
    assert ar.edge_q[0, 1, 0] == pytest.approx(0.5 + gamma * (-0.2 + gamma * 0.5))


@pytest.mark.parametrize("env, kw, power, min_visits", [
    ("bandit", {"episodes": 4}, 0.0, 1),
    ("bandit", {"episodes": 4}, 2.0, 5),
    ("random-mdp:seed=2,states=3,actions=2,steps=5", {}, 0.0, 1),
    ("late-fork:n=2,transitions=unknown", {"episodes": 2}, 3.0, 10),
])
def test_bellman_backup_equals_value_iteration_over_the_search_tree(env, kw, power, min_visits):
    """The incremental backup (which reads the net rewards off each simulation's path) gives
    exactly the Q that value iteration over the final tree gives (which reads them from the
    nodes): every edge of a real search under an unknown model."""
    problem = make_problem(env, **kw)
    task = problem.task()
    spec = f"bamcp:sims=4000,backup=bellman,power={power},min_visits={min_visits}"
    _, info = make_agent_config(spec).build(task, 3).action_info(0, task.start_state)
    tree = info["tree"]
    q, _ = bellman_reference(tree, task.discount, np.inf if power == 0 else power, min_visits)
    tried = tree.arrays.edge_visits[:tree.num_nodes] > 0
    assert tried.sum() > 100
    np.testing.assert_allclose(tree.arrays.edge_q[:tree.num_nodes][tried], q[tried], rtol=1e-9, atol=1e-9)


def test_power_mean_and_visit_threshold_of_a_node():
    tree = _node([[4, 1], [0, 3]], [[1.0, 5.0], [0.0, -1.0]])
    tree.arrays.node_value[0] = 0.25
    ar = tree.arrays
    assert P.bellman_node_value(ar, 0, np.inf, 1.0) == 5.0
    assert P.bellman_node_value(ar, 0, np.inf, 2.0) == 1.0  # the 1-visit edge is not trusted yet
    assert P.bellman_node_value(ar, 0, np.inf, 5.0) == 0.25  # no edge trusted: the mean return
    # p = 1: the visit-weighted mean of the trusted edges' Q; large p approaches the max.
    assert P.bellman_node_value(ar, 0, 1.0, 1.0) == pytest.approx((4 * 1.0 + 1 * 5.0 + 3 * -1.0) / 8)
    assert 4.5 < P.bellman_node_value(ar, 0, 60.0, 1.0) < 5.0


# --- known models: the searches against finite-horizon value iteration ---------------------------
def _delayed_reward_problem(regular_rl, horizon=11, R=0.115):
    """From state 0: action 0 pays 1 now; action 1 pays 0 now, then R at each step after.
    With the defaults and discount 0.95 action 0 is better (1 > 7.62 R); undiscounted, action
    1 is (10 R > 1). Rewards are deterministic (means 0 or 1, scaled), so every return is exact."""
    P_ = np.zeros((3, 2, 3))
    P_[0, 0, 1] = P_[0, 1, 2] = 1.0
    P_[1, 0, 1] = P_[2, 0, 2] = 1.0
    means = np.array([[1.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    scale = np.array([[1.0, 1.0], [1.0, 1.0], [R, 1.0]])
    return ARLProblem(num_actions=[2, 1, 1], transitions=P_, reward_means=means, reward_scale=scale, horizon=horizon,
                      discount=0.95, query_cost=0.5, regular_rl=regular_rl, transitions_known=True,
                      rewards_known=True, name="delayed-reward")


def test_known_model_with_discount_matches_value_iteration():
    """With discount 0.95 the search's root Q is the discounted value iteration's, exactly, and
    it picks the discounted optimum, which is not the undiscounted one (a backup that dropped
    the discount would pick action 1)."""
    problem = _delayed_reward_problem(regular_rl=True)
    q = finite_horizon_q(problem)[0, 0]
    assert int(np.argmax(q)) == 0 and int(np.argmax(finite_horizon_q(problem, discount=1.0)[0, 0])) == 1
    for backup in ("mean", "bellman"):
        d, info = make_agent_config(f"bamcp:sims=3000,backup={backup}").build(problem.task(), 0).action_info(0, 0)
        np.testing.assert_allclose(info["root_q"][1], q, rtol=1e-12)
        assert d.action == 0


def test_bellman_search_matches_value_iteration_in_arl():
    """ARL with a known deterministic model, on a tree small enough to be fully expanded
    (every edge of every node below the horizon tried): a query only costs c, so the Bellman
    backup's root Q is value iteration's Q for not querying and exactly c less for querying."""
    problem = _delayed_reward_problem(regular_rl=False, horizon=4, R=0.33)
    q = finite_horizon_q(problem)[0, 0]
    d, info = make_agent_config("bamcp:sims=20000,backup=bellman,selection=ucb").build(problem.task(), 0).action_info(0, 0)
    tree = info["tree"]
    ar = tree.arrays
    for v in range(tree.num_nodes):
        if ar.node_depth[v] < problem.horizon:
            nA = problem.num_actions[ar.node_state[v]]
            assert np.all(ar.edge_visits[v, :, :nA] > 0), v
    np.testing.assert_allclose(info["root_q"][0], q, rtol=1e-12)
    np.testing.assert_allclose(info["root_q"][1], q - 0.5, rtol=1e-12)
    assert tuple(d) == (False, 0)


# --- decision rules ----------------------------------------------------------------------------------
def test_decision_rules_read_the_same_tree():
    problem = make_problem("bandit", episodes=8)
    task = problem.task()
    results = {}
    for rule in ("max-q", "max-visits", "lcb"):
        d, info = make_agent_config(f"bamcp++-paper:sims=3000,u=2,decision={rule},lcb_z=2").build(task, 5).action_info(0, 0)
        results[rule] = (d, info)
    n = results["max-q"][1]["num_nodes"]
    trees = [r[1]["tree"].arrays for r in results.values()]
    for field in trees[0]._fields[:-1]:
        assert all(np.array_equal(getattr(trees[0], field)[:n], getattr(t, field)[:n]) for t in trees), field
    info = results["max-q"][1]
    q, n, se = info["root_q"], info["root_visits"], info["root_q_se"]
    flat = [(i, a) for i in range(2) for a in range(2)]
    assert tuple(results["max-q"][0]) == (bool(max(flat, key=lambda e: (q[e], n[e]))[0]),
                                          max(flat, key=lambda e: (q[e], n[e]))[1])
    best_n = max(flat, key=lambda e: (n[e], q[e]))
    assert tuple(results["max-visits"][0]) == (bool(best_n[0]), best_n[1])
    best_lcb = max(flat, key=lambda e: (q[e] - 2 * se[e], q[e]))
    assert tuple(results["lcb"][0]) == (bool(best_lcb[0]), best_lcb[1])
    assert np.all(np.isfinite(se)) and np.all(se > 0)
    # What the explain tools say the planner picks is its decision: one rule, both read it.
    from arlkit.explain import best_edge

    for rule, (d, info) in results.items():
        i, a = best_edge(info["tree"], 0, rule=rule, lcb_z=2)
        assert (bool(i), int(a)) == tuple(d), rule


# --- expansion parts see their context -----------------------------------------------------------------
#: The three expansions below are one kernel function, its rule picked by params[0], so that
#: the three searches compose one kernel (numba compiles a part combination, not a component).
_SHALLOW, _NO_QUERY_AT_ROOT, _NARROW = 0.0, 1.0, 2.0


@P.kernel_jit
def _ready_by_rule(node_visits, depth, remaining, num_children, params):
    if node_visits < 1:
        return P.ROLLOUT
    if params[0] == _SHALLOW:  # nodes at depth params[1] and below are never expanded
        return P.EXPAND if depth < params[1] else P.ROLLOUT
    if params[0] == _NO_QUERY_AT_ROOT:
        return P.EXPAND_WITHOUT_QUERIES if depth == 0 else P.EXPAND
    # progressive widening (a child per 50 visits), and a node with one step left never expands
    return P.EXPAND if num_children < 1 + node_visits // 50 and remaining > 1 else P.ROLLOUT


def _expansion(name, rule, depth=0.0):
    cls = attrs.frozen(type(name.replace("-", "_"), (), {
        "__doc__": "A test expansion.",
        "kernels": lambda self, planner, task: P.ExpansionKernels(_ready_by_rule, np.array([rule, depth]))}))
    return component("expansion", name)(cls)


@pytest.fixture(scope="module")
def context_parts():
    reg = get_registry()
    if "test-shallow" not in reg.components("expansion"):
        mod = type("TestParts", (), {"register_expansions": staticmethod(hookimpl(lambda register: [
            register(_expansion("test-shallow", _SHALLOW, 2.0)),
            register(_expansion("test-no-query-root", _NO_QUERY_AT_ROOT)),
            register(_expansion("test-narrow", _NARROW))]))})
        reg.add_plugin(mod, name="test-parts")
    return reg


def _tree(spec, env="random-mdp:seed=1,states=3,actions=2,steps=6", seed=0):
    task = make_problem(env).task()
    return make_agent_config(spec).build(task, seed).action_info(0, task.start_state)[1]["tree"]


@pytest.mark.slow  # compiles two search kernels that no other test uses
def test_expansion_sees_depth_remaining_and_children(context_parts):
    tree = _tree("bamcp:sims=2000,expansion=test-shallow")
    ar = tree.arrays
    n = tree.num_nodes
    assert ar.node_depth[:n].max() == 2  # nodes at depth 2 are never expanded
    tree = _tree("bamcp:sims=2000,expansion=test-no-query-root")
    assert tree.root_visits()[1].sum() == 0 and tree.root_visits()[0].sum() == 1999
    assert tree.arrays.edge_visits[1:tree.num_nodes, 1].sum() > 0  # queries below the root
    tree = _tree("bamcp-paper:sims=20000,u=1,expansion=test-narrow", env="random-mdp:seed=1,states=3,actions=2,steps=4")
    ar = tree.arrays
    n = tree.num_nodes
    counted = [sum(len(tree.children(v, i, a)) for i in range(2) for a in range(2)) for v in range(n)]
    assert counted == ar.node_children[:n].tolist()  # the counter the expansion reads is right
    # A node grows a child only while it has fewer than 1 + visits // 50 (the descent that
    # passed the test may add one more), and it did widen.
    children, visits = ar.node_children[:n], ar.node_visits[:n]
    assert np.all(children <= 2 + visits // 50) and children[0] > 5
    depth = ar.node_depth[:n]
    assert (depth == 3).sum() > 0 and depth.max() == 3  # a node with one step left never expands


# (A part's out-of-range action is a clear error in every build, with debug=true and with
# ARLKIT_DEBUG=1: tests/test_plugin_contract.py, through an installed plugin.)


def test_a_key_of_an_unchosen_part_says_which_part_it_belongs_to():
    # 'u' is UCB's key: with another selection rule it is unknown, and the error says how to get it.
    with pytest.raises(ArlkitError) as err:
        make_agent_config("bamcp++:selection=minmax,u=20")
    msg = str(err.value)
    assert msg.startswith("bamcp++: unknown key 'u' (it is a key of selection=ucb, and bamcp++'s selection "
                          "is minmax: add selection=ucb); accepted keys: ")
    with pytest.raises(ArlkitError) as err:
        make_agent_config("bamcp:zzz=1")
    assert "(it is a key of" not in str(err.value)  # a key of no part: no hint


# --- learning from estimates: the rollout's learn on unobserved steps ------------------------------
@P.kernel_jit
def _learn_counting(ws, params, s, a, r, s2, terminal, num_actions_s2):
    # ws[0, 0, 0]: calls with the prior-mean reward 0.5 (an unobserved step); ws[0, 0, 1]: others
    if r == 0.5:
        ws[0, 0, 0] += 1.0
    else:
        ws[0, 0, 1] += 1.0


@P.kernel_jit
def _choose_first(ws, params, s, num_actions_s):
    return 0


@pytest.fixture(scope="module")
def counting_rollouts():
    reg = get_registry()
    if "test-counting" not in reg.components("rollout"):
        classes = []
        for name, flag in (("test-counting", False), ("test-counting-unobserved", True)):
            classes.append(component("rollout", name)(attrs.frozen(type(f"Counting{flag}", (), {
                "__doc__": "Counts the calls of learn.",
                "kernels": lambda self, planner, task, flag=flag: P.RolloutKernels(
                    P.noop_prepare, P.noop_begin, _choose_first, _learn_counting, np.zeros(3), 1,
                    learn_unobserved=flag)}))))
        mod = type("CountingRollouts", (), {"register_rollouts": staticmethod(hookimpl(
            lambda register: [register(c) for c in classes]))})
        reg.add_plugin(mod, name="test-counting-rollouts")
    return reg


@pytest.mark.parametrize("flag", [False, True])
def test_learn_unobserved_calls_learn_on_every_unqueried_step_with_the_posterior_mean(counting_rollouts, flag):
    # One trial of a bandit with a Beta(0.5, 0.5) prior (mean 0.5): each simulation takes one
    # step. A queried step shows 0 or 1; an unqueried one (in the tree or the rollout) has
    # the prior mean 0.5, and only a part that asks for it learns from it.
    name = "test-counting-unobserved" if flag else "test-counting"
    sims = 500
    agent = make_agent_config(f"bamcp:sims={sims},rollout={name}").build(make_problem("bandit", episodes=1).task(), 0)
    _, info = agent.action_info(0, 0)
    queried = int(info["root_visits"][1].sum())
    assert 0 < queried < sims
    unobserved, observed = agent.ws[0, 0, 0], agent.ws[0, 0, 1]
    assert observed == queried
    assert unobserved == (sims - queried if flag else 0)


def test_q_m_learns_the_posterior_mean_on_an_unqueried_real_step():
    from arlkit.agents.base import Decision

    problem = make_problem("bandit", episodes=5)
    task = problem.task()
    for learn_from, expected in (("queries", 0.0), ("estimates", 0.2 * 0.5)):  # q_lr 0.2 x prior mean 0.5
        agent = make_agent_config(f"bamcp++:sims=10,learn_from={learn_from},q_lr=0.2").build(task, 0)
        agent.observe(0, 0, Decision(False, 1), None, 0, True)
        assert agent.q_m[0, 1] == pytest.approx(expected) and agent.q_m[0, 0] == 0.0
