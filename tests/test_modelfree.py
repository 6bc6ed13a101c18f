"""Model-free ARL agents: the Q-learner, the query heuristics and their plugin wiring.

Bounds are justified where they appear. Late Fork(4) x 30 episodes at c = 0.5: the fork's
arms pay 0 and 1 deterministically, so a random agent earns Binomial(30, 1/2) per run (mean
15, SD 2.74; over 20 seeds the SE of the mean is 0.61).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from arlkit import Observer, make_agent_config, make_problem, run
from arlkit.cli import main
from arlkit.errors import SpecError
from arlkit.modelfree import FirstN, QLearner, QLearnerAgent
from arlkit.registry import get_registry

SEEDS = range(20)


def late_fork():
    return make_problem("late-fork:n=4", episodes=30, cost=0.5)


def mean_return(problem, spec, seeds=SEEDS):
    cfg = make_agent_config(spec)
    return float(np.mean([run(problem, cfg, seed=s).total_return for s in seeds]))


class Recorder(Observer):
    """Keeps every decision's evidence and every step record."""

    def __init__(self):
        self.infos, self.steps = [], []

    def on_decision(self, t, state, decision, info):
        self.infos.append(info)

    def on_step(self, record, agent):
        self.steps.append(record)


# --- plugin wiring ------------------------------------------------------------------------
def test_components_are_listed_under_their_plugin(capsys):
    reg = get_registry()
    heur = reg.components("query-heuristic")
    for name in ("always", "never", "first-n", "mcch"):
        assert heur[name].plugin == "modelfree"
    agents = reg.components("agent")
    for name in ("q-learner", "first-n", "mcch"):
        assert agents[name].plugin == "modelfree"
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    section = out[out.index("query-heuristics:"):]
    for name in ("always", "never", "first-n", "mcch"):
        assert f"  {name}  [plugin: modelfree]" in section
    assert "  q-learner  [plugin: modelfree]" in out
    assert "      n=1  (an integer, >= 1)" in section
    assert "      mu=190.0  (a number, > 0.0)" in section


@pytest.mark.parametrize("spec, key", [("first-n:n=-2", "n"), ("mcch:mu=0", "mu"),
                                       ("first-n:epsilon=1.5", "epsilon"),
                                       ("q-learner:query=first-n,n=0", "n")])
def test_bad_values_exit_2_with_one_line_naming_the_key(capsys, spec, key):
    assert main(["run", "--env", "late-fork:n=4", "--agent", spec]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f" {key} must be " in err


def test_spec_routing_and_fixed_heuristics():
    cfg = make_agent_config("q-learner:query=mcch,mu=50,epsilon=0.2")
    assert cfg.epsilon == 0.2 and cfg.heuristic_config().mu == 50.0
    assert make_agent_config("first-n:n=3,epsilon=0.1").heuristic_config().n == 3
    assert make_agent_config("q-learner").heuristic_config().n == 1  # default part: first-n
    with pytest.raises(SpecError, match="fixed to first-n"):
        make_agent_config("first-n:query=mcch")
    with pytest.raises(SpecError, match="unknown key 'n'"):
        make_agent_config("mcch:n=3")


def test_same_seed_same_run_and_per_step_records():
    problem = late_fork()
    cfg = make_agent_config("first-n:n=2,epsilon=0.3")
    a, b = run(problem, cfg, seed=7), run(problem, cfg, seed=7)
    assert np.array_equal(a.actions, b.actions) and np.array_equal(a.queried, b.queried)
    assert a.queried.shape == (problem.horizon,) and a.queried.dtype == np.bool_
    assert a.extra["query_heuristic"]["name"] == "first-n"
    # act() and action_info() make the same decisions (the observer path uses action_info).
    c = run(problem, cfg, seed=7, observers=[Recorder()])
    assert np.array_equal(a.actions, c.actions) and np.array_equal(a.queried, c.queried)


# --- the learner --------------------------------------------------------------------------
def test_a_step_without_a_query_teaches_nothing_about_the_reward():
    task = late_fork().task()
    skip = QLearner(task, learning_rate=0.5, discount=1.0)
    skip.update(4, 1, None, 0, True)
    assert skip.Q[4] == [0.0, 0.0]
    skip.update(4, 1, 1.0, 0, True)
    assert skip.Q[4] == [0.0, 0.5]
    skip.update(4, 1, None, 0, True)  # still nothing
    assert skip.Q[4] == [0.0, 0.5]
    mean = QLearner(task, learning_rate=0.5, discount=1.0, unqueried="mean")
    mean.update(4, 0, None, 0, True)  # never queried: nothing to use
    assert mean.Q[4] == [0.0, 0.0]
    mean.update(4, 1, 1.0, 0, True)
    mean.update(4, 1, None, 0, True)  # uses the mean observed reward (1.0), learns nothing new about it
    assert mean.Q[4] == [0.0, 0.75] and mean.reward_count[4][1] == 1
    mean.update(3, 0, 0.0, 4, False)  # bootstraps from max Q[4]
    assert mean.Q[3] == [0.375]


def test_never_querying_learner_keeps_its_initial_values_and_earns_like_random():
    problem = late_fork()
    for spec in ("q-learner:query=never", "q-learner:query=never,unqueried=mean"):
        res = run(problem, make_agent_config(spec), seed=0)
        assert res.queries == 0
        assert all(v == 0.0 for row in res.extra["q_values"] for v in row)
    # The paper's TD-learning pathology: random exploration but no reward data, so it earns
    # the random agent's 15 per run (SE 0.61 over 20 seeds; 2.5 is four SEs).
    assert abs(mean_return(problem, "q-learner:query=never") - 15.0) < 2.5


def test_regular_rl_learner_learns_from_every_reward():
    res = run(make_problem("double-loop", steps=300), make_agent_config("q-learner:query=never"), seed=0)
    assert res.queries == 0 and res.query_cost == 0.0
    assert max(max(row) for row in res.extra["q_values"]) > 0.0


def test_optimistic_init_value():
    cfg = make_agent_config("first-n:init=optimistic")
    agent = cfg.build(late_fork().task(), 0)
    assert agent.learner.Q[0] == [5.0]  # R_max * min(5 steps, 1 / (1 - 0.95) = 20)
    cfg = make_agent_config("first-n:init=optimistic,optimistic_value=2.5")
    assert cfg.build(late_fork().task(), 0).learner.Q[4] == [2.5, 2.5]


# --- First-N ------------------------------------------------------------------------------
@pytest.mark.parametrize("env", ["late-fork:n=4", "random-mdp:seed=3", "early-fork:n=4"])
@pytest.mark.parametrize("n", [1, 3])
def test_first_n_never_queries_a_pair_more_than_n_times(env, n):
    problem = make_problem(env)
    for seed in range(3):
        rec = Recorder()
        res = run(problem, make_agent_config(f"first-n:n={n},epsilon=0.5"), seed=seed, observers=[rec])
        counts = {}
        for s, a in zip(res.states[res.queried], res.actions[res.queried]):
            counts[(s, a)] = counts.get((s, a), 0) + 1
        assert max(counts.values()) <= n
        # Every visit before the n-th query is queried: a pair's first min(visits, n) visits.
        visits = {}
        for s, a, q in zip(res.states, res.actions, res.queried):
            k = visits.get((s, a), 0)
            assert bool(q) == (k < n)
            visits[(s, a)] = k + 1
        # An exploratory step never picks a pair already queried n times.
        queried = {}
        for info, step in zip(rec.infos, rec.steps):
            if info["explored"]:
                assert queried.get((step.state, step.action), 0) < n
            if step.query:
                queried[(step.state, step.action)] = queried.get((step.state, step.action), 0) + 1
        assert res.extra["query_heuristic"]["query_counts"] == [
            [min(visits.get((s, a), 0), n) for a in range(k)] for s, k in enumerate(problem.num_actions)]


def test_first_n_exploration_restricted_to_unsaturated_pairs():
    task = late_fork().task()
    h = FirstN(task, 2)
    h.counts[4] = [2, 1]
    assert h.explore_actions(4, [0, 1]) == [1]
    h.counts[4] = [2, 2]
    assert h.explore_actions(4, [0, 1]) == []  # the agent then acts greedily
    learner = QLearner(task)
    learner.Q[4] = [0.0, 1.0]
    agent = QLearnerAgent(task, 0, learner, h, epsilon=1.0)
    assert all(agent.act(t, 4) == (False, 1) for t in range(50))


def test_first_n_beats_random_on_late_fork():
    problem = late_fork()
    rand = mean_return(problem, "random")
    # Measured over these 20 seeds: random 15.25 (SD 1.8), first-n (n=1) 25.4 (SD 1.7),
    # first-n:n=3 17.9 (SD 1.2; it pays for 18 queries, 12 of them on unavoidable steps).
    # The SE of a difference of two 20-seed means is about 0.5, so the margins (7.0 below a
    # gap of 10.1; 1.0 below a gap of 2.6) are 3 SEs or more.
    assert mean_return(problem, "first-n") > rand + 7.0
    assert mean_return(problem, "first-n:n=3,epsilon=0.1") > rand + 1.0


# --- MCCH ---------------------------------------------------------------------------------
def test_mcch_stops_querying_and_never_resumes():
    problem = late_fork()
    for spec in ("mcch:mu=280", "mcch:mu=200,epsilon=0.3", "mcch:mu=2"):
        for seed in range(5):
            rec = Recorder()
            res = run(problem, make_agent_config(spec), seed=seed, observers=[rec])
            summary = res.extra["query_heuristic"]
            q = res.queried
            k = int(q.sum())
            assert q[:k].all() and not q[k:].any()  # a prefix of queries, then none
            assert summary["stopped"] and summary["stop_step"] == k
            assert summary["stop_episode"] == k // 5
            # After the stop: no exploration, Q fixed, greedy actions only.
            final_q = res.extra["q_values"]
            for t in range(k, problem.horizon):
                info = rec.infos[t]
                assert not info["explored"]
                assert info["q_values"] == final_q[res.states[t]]
                assert info["q_values"][res.actions[t]] == max(info["q_values"])


def test_mcch_condition():
    problem = late_fork()  # T = 150 steps, Q_max = 5, E * Q_max = (150 - t) * 1
    # c * mu = 150 >= E * (Q_max - V_0) = 150 at t = 0: it never queries at all.
    res = run(problem, make_agent_config("mcch:mu=300"), seed=0)
    assert res.queries == 0 and res.extra["query_heuristic"]["stop_step"] == 0
    # c * mu = 1: the bound stays above 1 until the last step's E = 1/5, E * (5 - V) <= 1.
    res = run(problem, make_agent_config("mcch:mu=2"), seed=0)
    assert res.queries == problem.horizon - 1
    # While V_t = 0 (it takes 4 episodes for a value to reach the start state), MCCH queries
    # while (150 - t) > c * mu: mu = 280 gives exactly 10 queries (two episodes).
    assert run(problem, make_agent_config("mcch:mu=280"), seed=0).queries == 10


def test_mcch_beats_random_on_late_fork():
    problem = late_fork()
    rand = mean_return(problem, "random")
    # mu tuned for this task (as the paper tuned MCCH per task): two episodes of queries.
    # Measured over these 20 seeds: 21.55 (SD 5.9) vs random 15.25 (SD 1.8); a run either
    # learns the fork in those two episodes (return ~23) or keeps guessing (~10). The SE of
    # the difference is 1.4, so the margin 3.0 is 2.4 SEs below the measured gap of 6.3.
    assert mean_return(problem, "mcch:mu=280,epsilon=0.5") > rand + 3.0


def test_mcch_summary_without_a_stop():
    res = run(make_problem("late-fork:n=4", episodes=2), make_agent_config("mcch:mu=0.5"), seed=0)
    assert res.queries == 10 and res.extra["query_heuristic"]["stopped"] is False


# --- speed --------------------------------------------------------------------------------
def test_a_model_free_step_costs_microseconds():
    problem = make_problem("random-mdp:steps=100000")
    cfg = make_agent_config("first-n:n=3,epsilon=0.1")
    started = time.perf_counter()
    res = run(problem, cfg, seed=0)
    wall = time.perf_counter() - started
    assert res.steps == 100_000
    # Measured ~1.2 s on a laptop-class core (about 1 s of it the environment's own step);
    # 10 s leaves room for a loaded machine and still rules out millisecond steps.
    assert wall < 10.0
    # The agent alone (act + observe), without the environment: a few microseconds a step.
    agent = make_agent_config("mcch:mu=2").build(problem.task(), 0)
    rng = np.random.default_rng(0)
    nxt = rng.integers(5, size=50_000).tolist()
    rew = (rng.random(50_000) < 0.5).astype(float).tolist()
    s = 0
    started = time.perf_counter()
    for t in range(50_000):
        q, a = agent.act(t, s)
        agent.observe(t, s, (q, a), rew[t] if q else None, nxt[t], False)
        s = nxt[t]
    per_step = (time.perf_counter() - started) / 50_000
    assert per_step < 50e-6
