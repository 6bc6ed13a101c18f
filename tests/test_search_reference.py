"""Exact references for the compiled search, through the public planner API (issue 23, item 5).

Two laws that no golden tree pins down on its own: the episode-end countdown over several
episodes (a fully expanded tree with a known model equals finite-horizon value iteration,
from every real step of a two-episode Late Fork), and the law of the marginalised reward
draws (every query edge's children are visited with the Beta-Bernoulli predictive given the
rewards observed on the path to it, and an unqueried step earns that predictive's mean).
"""

from __future__ import annotations

import attrs
import numpy as np
import pytest

from arlkit import ARLProblem, make_agent_config, make_problem
from arlkit.environments import late_fork
from arlkit.value_iteration import finite_horizon_q


def _known_late_fork(discount):
    """Late Fork, N = 2, two episodes (L = 3, horizon 6), known transitions and rewards: the
    fork pays 0 or 1 surely, so every return in the tree is exact."""
    problem = late_fork(n=2, episodes=2, fork_means=(0.0, 1.0), query_cost=0.25)
    return attrs.evolve(problem, rewards_known=True, discount=discount)


def _fully_expanded(tree, num_actions, horizon, root_t):
    ar = tree.arrays
    for v in range(tree.num_nodes):
        if root_t + ar.node_depth[v] < horizon:
            nA = num_actions[ar.node_state[v]]
            if not np.all(ar.edge_visits[v, :, :nA] > 0):
                return False
    return True


@pytest.mark.parametrize("discount", [1.0, 0.9])
@pytest.mark.parametrize("root_t", range(6))
def test_a_fully_expanded_tree_equals_value_iteration_over_two_episodes(root_t, discount):
    """From every real step of both episodes (so the countdown starts at every offset in an
    episode, and the root's episode ends inside the tree), the Bellman backup's root Q is
    value iteration's Q for not querying, and exactly the query cost less for querying. A
    countdown that ended an episode a step early or late would reset to the start state
    before the fork (or pass it), which changes the value by a fork reward."""
    problem = _known_late_fork(discount)
    L = problem.steps_per_episode
    assert L == 3 and problem.horizon == 6
    state = root_t % L  # the chain is deterministic: the state at step t is t mod L
    q = finite_horizon_q(problem)[root_t, state]
    agent = make_agent_config("bamcp:sims=4000,backup=bellman,selection=ucb,u=10").build(problem.task(), 0)
    decision, info = agent.action_info(root_t, state)
    nA = problem.num_actions[state]
    assert _fully_expanded(info["tree"], problem.num_actions, problem.horizon, root_t)
    np.testing.assert_allclose(info["root_q"][0, :nA], q[:nA], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(info["root_q"][1, :nA], q[:nA] - problem.query_cost, rtol=1e-12, atol=1e-12)
    assert not decision.query and decision.action == int(np.argmax(q[:nA]))


def test_the_value_iteration_reference_sees_the_second_episode():
    """The reference itself: from step 0 the fork pays once per episode (the undiscounted
    optimum is 2, one per episode), from the second episode's first step once."""
    problem = _known_late_fork(1.0)
    q = finite_horizon_q(problem)
    assert q[0, 0, 0] == 2.0 and q[3, 0, 0] == 1.0 and q[2, 2].tolist() == [1.0, 2.0]


def _one_way_ring(discount):
    """Three states with one action each, 0 -> 1 -> 2 -> 1 (the reset, not the transition,
    brings an episode back to 0), three episodes of 3 steps paying 1, 0 and 0.5, all known,
    in regular RL (no query edge whose cost would lower some paths' returns): every
    simulation, rollouts included, sees the same return, so the mean backup's root Q is exact
    after any number of simulations. A rollout that missed a reset would walk 1, 2, 1, ...
    and earn 0.5 where 1 is due; one that dropped the discount would sum rewards that should
    shrink."""
    transitions = np.zeros((3, 1, 3))
    transitions[0, 0, 1] = transitions[1, 0, 2] = transitions[2, 0, 1] = 1.0
    return ARLProblem(num_actions=[1, 1, 1], transitions=transitions, reward_means=[[1.0], [0.0], [1.0]],
                      reward_scale=np.array([[1.0], [1.0], [0.5]]), episode_length=3, horizon=9, discount=discount,
                      regular_rl=True, transitions_known=True, rewards_known=True, name="one-way-ring")


@pytest.mark.parametrize("spec", ["bamcp:sims=300", "bamcp++:sims=300"])
@pytest.mark.parametrize("discount", [1.0, 0.8])
def test_rollouts_over_several_episodes_equal_value_iteration(spec, discount):
    """Rollouts (not only the tree) count the episode down, reset and discount as value
    iteration does: from every real step of three episodes, the root Q of both planners'
    default parts is value iteration's, exactly."""
    problem = _one_way_ring(discount)
    q = finite_horizon_q(problem)
    assert q[0, 0, 0] == pytest.approx(sum(r * discount ** k for k, r in enumerate([1, 0, 0.5] * 3)), rel=1e-12)
    for t in range(problem.horizon):
        state = [0, 1, 2][t % 3]
        _, info = make_agent_config(spec).build(problem.task(), t).action_info(t, state)
        assert info["root_visits"][1, 0] >= 290  # all but the first rollouts from the root (BAMCP++: k = 10)
        np.testing.assert_allclose(info["root_q"][1, 0], q[t, state, 0], rtol=1e-12, atol=1e-12, err_msg=f"t={t}")


# --- the reward law --------------------------------------------------------------------------
ALPHA = (1.5, 0.5)  # Beta prior per arm of the two-armed bandit: successes ...
BETA = (0.5, 1.0)  # ... and failures (asymmetric, so that swapped counts would show)


def _path_counts(ar, node, num_actions):
    """(hits, draws) per arm observed on the path from the root to ``node`` (query edges only)."""
    hits, draws = np.zeros(num_actions), np.zeros(num_actions)
    while ar.node_parent[node] >= 0:
        i, a = divmod(int(ar.node_edge[node]), num_actions)
        if i == 1:
            draws[a] += 1
            hits[a] += int(ar.node_reward[node])
        node = int(ar.node_parent[node])
    return hits, draws


def test_marginalised_reward_draws_follow_the_beta_bernoulli_predictive():
    """At every node of a real search, a query edge of arm a leads to the reward-1 child with
    probability (alpha_a + h) / (alpha_a + beta_a + n), where h of the n queried draws of a on
    the path paid 1 (the Polya urn the Beta-Bernoulli predictive is); an unqueried step earns
    that probability times the scale, exactly. Each child count is a sum of Bernoulli draws
    given the past, so its frequency has standard error sqrt(p (1 - p) / n): every edge with
    at least 400 visits is held to 5 of them (fixed seed; a false alarm has probability below
    1e-6 per edge). A draw that forgot its own hits (p = alpha / (alpha + beta + n)) is off by
    at least 0.19 after one hit, over 9 standard errors at 400 visits."""
    problem = make_problem("bandit", episodes=4, cost=0.0)  # free queries: query edges get visits
    A = problem.max_actions
    spec = (f"bamcp:sims=60000,reward_alpha={ALPHA[0]};{ALPHA[1]},reward_beta={BETA[0]};{BETA[1]},"
            "selection=ucb,u=3")
    _, info = make_agent_config(spec).build(problem.task(), 11).action_info(0, 0)
    tree = info["tree"]
    ar = tree.arrays
    alpha, beta = np.array(ALPHA), np.array(BETA)
    checked = after_a_draw = unqueried = 0
    for node in range(tree.num_nodes):
        hits, draws = _path_counts(ar, node, A)
        p = (alpha + hits) / (alpha + beta + draws)
        for a in range(A):
            for child in tree.children(node, 0, a):  # unqueried: the predictive mean, no draw
                assert ar.node_net[child] == pytest.approx(p[a], rel=1e-12), (node, a)
                unqueried += 1
            kids = tree.children(node, 1, a)
            n = int(ar.edge_visits[node, 1, a])
            if n < 400:
                continue
            assert sum(int(ar.node_visits[c]) for c in kids) == n
            ones = sum(int(ar.node_visits[c]) for c in kids if ar.node_reward[c] == 1)
            se = np.sqrt(p[a] * (1 - p[a]) / n)
            assert abs(ones / n - p[a]) <= 5 * se, (node, a, ones, n, p[a])
            checked += 1
            after_a_draw += draws[a] > 0
    # Enough edges, including ones whose arm was already drawn on the path (h and n in the law).
    assert checked >= 10 and after_a_draw >= 5 and unqueried >= 20, (checked, after_a_draw, unqueried)
