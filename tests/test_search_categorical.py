"""The compiled search with categorical rewards: a categorical belief with the two levels
(0, scale) and the Dirichlet (beta, alpha) gives exactly today's Beta-Bernoulli trees; the
level draws follow the Dirichlet-multinomial; with known rewards the search plans as value
iteration does; whole runs on categorical problems (Taxi's levels included)."""

from __future__ import annotations

import numpy as np
import pytest

from arlkit import ARLProblem, make_agent_config, make_problem, run
from arlkit.value_iteration import finite_horizon_q

#: (environment, problem keywords, planner spec, seed, alpha, beta). Every default part of
#: both presets, Dirichlet transitions, three actions, a scale of 1/3, an asymmetric prior.
CASES = [
    ("bandit", {"episodes": 4}, "bamcp:sims=300", 7, 0.5, 0.5),
    ("bandit", {"episodes": 6}, "bamcp++:sims=500,k=3", 7, 2.0, 0.7),
    ("late-fork:n=2,transitions=unknown", {"episodes": 3}, "bamcp++:sims=400,k=3", 5, 0.5, 0.5),
    ("random-mdp:seed=3,steps=6", {}, "bamcp:sims=300", 11, 1.0, 3.0),
    ("early-fork:n=3,rewards=scaled", {"episodes": 3}, "bamcp:sims=400,selection=minmax,backup=bellman", 2, 0.5, 1.5),
]


def _trees(env, kwargs, spec, seed, alpha, beta, steps=3):
    """The search trees of the first ``steps`` real steps of a run with each belief, and the
    runs' decisions, stepping both agents through the same outcomes."""
    problem = make_problem(env, **kwargs)
    task = problem.task()
    agents = [make_agent_config(f"{spec},rewards=beta-bernoulli,reward_alpha={alpha},reward_beta={beta}"),
              make_agent_config(f"{spec},rewards=categorical,reward_prior={beta};{alpha}")]
    built = [a.build(task, seed) for a in agents]
    out = [[], []]
    rng = np.random.default_rng(seed)
    state = task.start_state
    for t in range(min(steps, task.horizon)):
        infos = [b.action_info(t, state) for b in built]
        for k, (decision, info) in enumerate(infos):
            tree = info["tree"]
            arrays = {name: getattr(tree.arrays, name)[:tree.num_nodes].copy() for name in tree.arrays._fields
                      if name != "num_nodes"}
            out[k].append((tuple(decision), info["sims"], info["transitions"], tree.num_nodes, arrays))
        decision = infos[0][0]
        step = problem.step(t, state, True, decision.action, rng)  # query, so that both beliefs move
        for b in built:
            b.observe(t, state, type(decision)(True, decision.action), step.observed_reward, step.next_state,
                      step.episode_end)
        state = step.next_state
    return out


@pytest.mark.parametrize("case", CASES, ids=[f"{c[2]}-{c[0]}" for c in CASES])
def test_two_levels_give_exactly_the_beta_bernoulli_trees(case):
    beta_trees, cat_trees = _trees(*case)
    for (d1, s1, n1, m1, a1), (d2, s2, n2, m2, a2) in zip(beta_trees, cat_trees):
        assert (d1, s1, n1, m1) == (d2, s2, n2, m2)
        for name in a1:
            assert np.array_equal(a1[name], a2[name]), name  # bit for bit, floats included


def test_level_draws_follow_the_dirichlet_multinomial():
    # Two observed draws from one pair within a simulation: P(i, j) = c_i (c_j + [i == j]) /
    # (C (C + 1)), as drawing the level probabilities once and then two levels would; 5 SEs.
    import numba

    from arlkit.search import belief_model as BM
    from arlkit.search import kernel as K

    counts = np.array([[[0.5, 2.0, 1.5]]])
    levels = np.array([[[-1.0, 0.0, 4.0]]])
    trans = np.ones((1, 1, 1))
    rewards = K.CategoricalRewardArrays(levels, counts, counts.sum(-1), np.zeros((1, 1), dtype=np.bool_), None)
    belief = K.BeliefArrays(
        rewards._replace(mean_reward=K.mean_rewards(rewards)),
        K.TransitionArrays(trans, np.ones((1, 1), dtype=np.bool_), trans, trans.sum(-1)))
    settings = K.SearchSettings(0, 1000, 1000, 1.0, 0.5, False, 0, 1000, np.ones(1, dtype=np.int64), False)
    sim_step = BM.sim_step_levels

    @numba.njit
    def pairs(n, belief, settings):
        model = K.CategoricalModelScratch(np.zeros((1, 1, 3)), np.zeros((1, 1)), np.zeros((1, 1), dtype=np.int64),
                                          np.zeros((1, 1, 1)), np.zeros((1, 1), dtype=np.int64), np.zeros((1, 1)))
        out = np.zeros((3, 3))
        mean = 0.0
        for k in range(n):
            _, i, _, _ = sim_step(0, 0, 2 * k + 1, belief, model, settings, True, False)
            _, j, _, _ = sim_step(0, 0, 2 * k + 1, belief, model, settings, True, False)
            out[i, j] += 1
            r, lv, _, _ = sim_step(0, 0, 2 * k + 2, belief, model, settings, False, False)
            mean += r
        return out / n, mean / n

    K.seed_rng(3)
    n = 200_000
    freq, unobserved = pairs(n, belief, settings)
    c = counts[0, 0]
    C = c.sum()
    expected = c[:, None] * (c[None, :] + np.eye(3)) / (C * (C + 1))
    se = np.sqrt(expected * (1 - expected) / n)
    assert np.all(np.abs(freq - expected) < 5 * se), (freq, expected)
    # An unobserved reward is the predictive mean, exactly, with no random draw.
    assert unobserved == pytest.approx(float((c / C) @ levels[0, 0]), abs=1e-12)


def _taxi_like():
    """Two states; Taxi's levels; from state 0 action 1 pays 20 or -10 (mean 8), action 0
    a sure -1; state 1 has one action paying -1."""
    probs = np.zeros((2, 2, 3))
    probs[0, 0] = (0, 1, 0)
    probs[0, 1] = (0.4, 0, 0.6)
    probs[1, 0] = (0, 1, 0)
    trans = np.zeros((2, 2, 2))
    trans[0, :, 1] = 1.0
    trans[1, :, 0] = 1.0
    return ARLProblem(num_actions=[2, 1], transitions=trans, reward_levels=(-10.0, -1.0, 20.0), reward_probs=probs,
                      episode_length=2, horizon=8, transitions_known=True, name="taxi-like")


def test_with_known_rewards_the_search_decides_as_value_iteration_without_a_query():
    import attrs

    # As tests/test_search.py checks for Bernoulli rewards: the first decision of a search
    # with the rewards known (querying can only cost c). u = 30: returns here span about
    # -40..80, and u = 3 explores so little that a rarely tried edge's few rollouts decide.
    problem = attrs.evolve(_taxi_like(), rewards_known=True)
    q = finite_horizon_q(problem)[0, 0]
    task = problem.task()
    for seed in range(3):
        decision, info = make_agent_config("bamcp-paper:sims=20000,u=30").build(task, seed).action_info(0, 0)
        assert not decision.query and decision.action == int(np.argmax(q)) == 1, info["root_q"]


def test_runs_on_categorical_problems():
    # BAMCP++ on the Taxi-like chain learns that action 1 pays more (mean 8 against -1) and
    # queries it; fixed seeds, 5 runs: at least 3 of the 4 episodes take it in every run. The
    # paper's UCB (u = 3) is pinned: this tests the categorical search, not the selection rule
    # (with selection=minmax one of these five seeds takes action 1 in only one episode).
    problem = _taxi_like()
    for seed in range(5):
        res = run(problem, make_agent_config("bamcp++-paper:sims=3000"), seed=seed)
        assert (res.actions[::2] == 1).sum() >= 3 and res.queries >= 1
    res = run(make_problem("categorical-bandit:trials=8"), make_agent_config("bamcp:sims=500,reuse=true"), seed=1)
    assert res.steps == 8


@pytest.mark.slow  # the same searches in pure Python, in subprocesses
def test_compiled_and_pure_python_categorical_searches_give_the_same_trees():
    import json
    import os
    import subprocess
    import sys

    code = """
import json
from arlkit import make_problem, make_agent_config
p = make_problem("random-mdp:seed=3,states=3,actions=2,steps=6,levels=-1;0;2")
out = {}
for spec in ["bamcp-paper:sims=300,u=2", "bamcp++-paper:sims=300,u=2,k=3"]:
    d, info = make_agent_config(spec).build(p.task(), 7).action_info(0, 0)
    out[spec] = [list(d), info["num_nodes"], info["root_visits"].tolist(), info["root_q"].tolist()]
print(json.dumps(out))
"""
    results = []
    for disable in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable)
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
        assert proc.returncode == 0, proc.stderr
        results.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert results[0] == results[1]


def test_a_categorical_run_can_be_recorded(tmp_path):
    from arlkit.cli import main

    path = tmp_path / "cat.rrd"
    assert main(["run", "--env", "categorical-bandit:trials=3", "--agent", "bamcp:sims=50", "--record",
                 str(path), "--quiet"]) == 0
    assert path.stat().st_size > 0
