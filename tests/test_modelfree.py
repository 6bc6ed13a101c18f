"""Model-free ARL agents: the Q-learner, the query heuristics and their plugin wiring.

Bounds are justified where they appear. Late Fork(4) x 30 episodes at c = 0.5: the fork's
arms pay 0 and 1 deterministically, so a random agent earns Binomial(30, 1/2) per run (mean
15, SD 2.74; over 20 seeds the SE of the mean is 0.61). Early Fork(5) x 30: a random agent
earns 0.8 an episode in expectation (24 a run, SD about 1.1).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from arlkit import Decision, Observer, make_agent_config, make_problem, run
from arlkit.cli import main
from arlkit.errors import ConfigError, SpecError
from arlkit.modelfree import FirstN, QLearner, QLearnerAgent
from arlkit.modelfree.episode_values import greedy_value, optimistic_value
from arlkit.registry import get_registry

SEEDS = range(20)


def late_fork():
    return make_problem("late-fork:n=4", episodes=30, cost=0.5)


def early_fork():
    return make_problem("early-fork:n=5,rewards=scaled", episodes=30, cost=0.5)  # the measured numbers below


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
    assert "      mu=40.0  (a number, > 0.0)" in section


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
def test_unqueried_steps_use_the_reward_estimate_or_teach_nothing():
    task = late_fork().task()
    est = QLearner(task, learning_rate=0.5, discount=1.0)  # unqueried=estimate, empirical, online
    est.update(4, 1, None, 0, True)  # never queried: no estimate yet, so no update
    assert est.Q[4] == [0.0, 0.0] and est.visits[4] == [0, 1]
    est.update(4, 1, 1.0, 0, True)
    assert est.Q[4] == [0.0, 0.5]
    est.update(4, 1, None, 0, True)  # the estimate (mean observed reward 1.0) stands in
    assert est.Q[4] == [0.0, 0.75] and est.reward_count[4][1] == 1 and est.reward_max[4][1] == 1.0
    est.update(3, 0, 0.0, 4, False)  # bootstraps from max Q[4]
    assert est.Q[3] == [0.375]
    est.update(3, 0, None, 4, False)  # unqueried: 0 (its mean) + 0.75
    assert est.Q[3] == [0.5625]
    assert est.next_counts[3][0] == [0, 0, 0, 0, 2] and sum(est.next_counts[4][1]) == 0  # ends uncounted
    skip = QLearner(task, learning_rate=0.5, discount=1.0, unqueried="skip")
    skip.update(4, 1, 1.0, 0, True)
    skip.update(4, 1, None, 0, True)  # nothing
    assert skip.Q[4] == [0.0, 0.5]
    post = QLearner(task, learning_rate=0.5, discount=1.0, reward_estimate="posterior", reward_prior=0.5)
    assert post.reward_estimate(4, 0) == 0.5  # the Beta(0.5, 0.5) prior mean, times scale 1
    post.update(4, 0, None, 0, True)
    assert post.Q[4] == [0.25, 0.0]
    post.update(4, 1, 1.0, 0, True)
    assert post.reward_estimate(4, 1) == 0.75  # (1 + 0.5) / (1 + 1)
    with pytest.raises(ConfigError, match="unqueried must be one of estimate, skip"):
        QLearner(task, unqueried="mean")


def test_backward_replay_carries_a_reward_to_the_first_step_in_one_episode():
    task = late_fork().task()
    steps = [(s, 0, 0.0, s + 1, False) for s in range(4)] + [(4, 1, 1.0, 0, True)]
    online = QLearner(task, learning_rate=1.0, discount=1.0)
    replay = QLearner(task, learning_rate=1.0, discount=1.0, replay="backward")
    for s, a, r, nxt, end in steps:
        online.update(s, a, r, nxt, end)
        replay.update(s, a, r, nxt, end)
        if not end:
            assert replay.Q[s] == [0.0]  # deferred to the episode's end
    assert online.Q[0] == [0.0] and online.Q[4] == [0.0, 1.0]  # one step back per episode
    assert [replay.Q[s][0] for s in range(4)] == [1.0] * 4 and replay.Q[4] == [0.0, 1.0]
    # A run of one episode has nothing to replay into: the updates stay online.
    assert not QLearner(make_problem("random-mdp").task(), replay="backward").replay


def test_first_n_propagates_a_queried_reward_through_unqueried_steps_to_the_start():
    problem = late_fork()
    for spec in ("first-n:init=zero,replay=none", "first-n"):
        res = run(problem, make_agent_config(spec), seed=0)
        q = res.extra["q_values"]
        # The start state was queried once, on its first visit, before any value reached it
        # (with replay=none its one queried update bootstrapped from 0).
        assert res.extra["query_heuristic"]["query_counts"][0] == [1]
        # Its value now is the fork's best value carried back four unqueried steps.
        assert q[4][1] == pytest.approx(1.0, abs=1e-6)
        assert q[0][0] == pytest.approx(0.95 ** 4 * max(q[4]), abs=1e-3)
    skip = run(problem, make_agent_config("first-n:init=zero,replay=none,unqueried=skip"), seed=0)
    assert skip.extra["q_values"][0] == [0.0]  # without the estimate nothing ever reaches it


def test_never_querying_learner_keeps_its_initial_values_and_earns_like_random():
    problem = late_fork()
    for spec, init in (("q-learner:query=never", 5.0), ("q-learner:query=never,init=zero", 0.0)):
        res = run(problem, make_agent_config(spec), seed=0)
        assert res.queries == 0
        assert all(v == init for row in res.extra["q_values"] for v in row)
    # The paper's TD-learning pathology: no reward data, every action tied for ever, so it
    # earns the random agent's 15 per run (SE 0.61 over 20 seeds; 2.5 is four SEs).
    assert abs(mean_return(problem, "q-learner:query=never") - 15.0) < 2.5


def test_regular_rl_learner_learns_from_every_reward():
    res = run(make_problem("double-loop", steps=300), make_agent_config("q-learner:query=never,init=zero"),
              seed=0)
    assert res.queries == 0 and res.query_cost == 0.0
    assert max(max(row) for row in res.extra["q_values"]) > 0.0


def test_optimistic_init_value():
    cfg = make_agent_config("first-n")
    agent = cfg.build(late_fork().task(), 0)
    assert agent.learner.Q[0] == [5.0]  # R_max * min(5 steps, 1 / (1 - 0.95) = 20)
    cfg = make_agent_config("first-n:optimistic_value=2.5")
    assert cfg.build(late_fork().task(), 0).learner.Q[4] == [2.5, 2.5]
    assert make_agent_config("first-n:init=zero").build(late_fork().task(), 0).learner.Q[4] == [0.0, 0.0]


# --- heuristics as plugins ---------------------------------------------------------------
def test_a_heuristic_is_built_with_the_runs_generator(monkeypatch):
    import arlkit_plugins.modelfree as mf

    built = []
    real = mf.build_heuristic
    monkeypatch.setattr(mf, "build_heuristic", lambda c, t, l, rng: built.append(rng) or real(c, t, l, rng))
    task = late_fork().task()
    for seed in (0, 0, 1):
        make_agent_config("first-n").build(task, seed)
    draws = [g.random() for g in built]
    assert draws[0] == draws[1] != draws[2]


def test_a_heuristic_config_with_the_old_build_signature_still_works():
    import arlkit_plugins.modelfree as mf

    class Old:
        def build(self, task, learner):
            return ("old", learner)

    class New:
        def build(self, task, learner, rng):
            return ("new", rng)

    class Flexible:
        def build(self, *args):
            return ("flexible", len(args))

    assert mf.build_heuristic(Old(), None, "L", "G") == ("old", "L")
    assert mf.build_heuristic(New(), None, "L", "G") == ("new", "G")
    assert mf.build_heuristic(Flexible(), None, "L", "G") == ("flexible", 3)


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


def test_first_n_beats_random_on_late_and_early_fork():
    late = late_fork()
    rand = mean_return(late, "random")
    # Measured over these 20 seeds: random 15.25 (SD 1.86); first-n (n=1) 26.0 (SD 0: it
    # queries the 4 unavoidable pairs and both arms once, then always takes the paying arm).
    # The SE of the difference is 0.42, so the margin 8.0 is 6 SEs below the gap of 10.75.
    assert mean_return(late, "first-n") > rand + 8.0
    early = early_fork()
    rand = mean_return(early, "random")
    first_n = mean_return(early, "first-n")
    # Measured: random 23.92 (SD 1.05), first-n 24.59 (SD 0.21; 10 queries, chain A found in
    # the first two episodes). The target is >= 23 (30 SEs of first-n's mean below);
    # against random the gap is 0.67 with SE 0.24: a margin of 0.2 leaves 2 SEs.
    assert first_n >= 23.0
    assert first_n > rand + 0.2


# --- MCCH ---------------------------------------------------------------------------------
def _tiny_fork(transitions="known", episodes=10):
    """Late Fork(1): an unavoidable step, then the fork; 2 steps an episode."""
    return make_problem(f"late-fork:n=1,transitions={transitions}", episodes=episodes, cost=0.5)


def _feed(agent, t, steps):
    for s, a, r, nxt, end in steps:
        agent.observe(t, s, Decision(True, a), r, nxt, end)
        t += 1
    return t


def test_mcch_bound_by_hand_on_a_tiny_fork():
    task = _tiny_fork().task()  # T = 20 steps, 10 episodes of 2, c = 0.5
    agent = make_agent_config("mcch:mu=7.9").build(task, 0)
    h = agent.heuristic
    # Before any evidence: E = 10, Q_max = 2 (both steps at their scale 1), V_0 = 0.
    assert h.bound(0, 0) == (10.0, 2.0, 0.0)
    # Episode 0: the unavoidable step pays 0, arm 1 pays 1; episode 1: 0 again, arm 1 pays 0.
    t = _feed(agent, 0, [(0, 0, 0.0, 1, False), (1, 1, 1.0, 0, True)])
    t = _feed(agent, t, [(0, 0, 0.0, 1, False), (1, 1, 0.0, 0, True)])
    # Q_max = 0 (the unavoidable pair has only paid 0) + 1 (arm 0 never queried: its scale;
    # arm 1 has paid 1). V_t: the exploiting policy takes arm 1 (Q 0.5 against the untried
    # arm's 0), paying its mean 0.5. E = 8 whole episodes left.
    assert agent.learner.Q[1] == [2.0, 0.5]  # arm 0 still at its optimistic initial value
    E, q_max, v = h.bound(t, 0)
    assert (E, q_max, v) == (8.0, 1.0, 0.5)
    # E * (Q_max - V_t) = 4: mu = 7.9 queries (c * mu = 3.95 < 4), mu = 8 stops (4 < 4 fails).
    h.start_step(t, 0)
    assert h.stop_step is None and h.last_decision["bound"] == 4.0
    stopper = make_agent_config("mcch:mu=8").build(task, 0)
    t = _feed(stopper, 0, [(0, 0, 0.0, 1, False), (1, 1, 1.0, 0, True)])
    t = _feed(stopper, t, [(0, 0, 0.0, 1, False), (1, 1, 0.0, 0, True)])
    stopper.heuristic.start_step(t, 0)
    assert stopper.heuristic.stop_step == 4
    assert stopper.learner.Q[1] == [0.0, 0.5]  # at the stop, the untried arm's optimism is dropped
    assert not stopper.heuristic.exploring and not stopper.heuristic.learning


def test_mcch_values_with_unknown_transitions():
    task = _tiny_fork("unknown").task()
    learner = make_agent_config("mcch").build(task, 0).learner
    # Untried pairs may lead anywhere: Q_max lets them lead to the best state.
    assert optimistic_value(task, learner, 0, 2) == 2.0
    learner.update(0, 0, 0.0, 1, False)
    assert optimistic_value(task, learner, 0, 2) == 1.0  # seen: 0 -> 1, which pays at most 1
    # V_t gives an untried pair nothing after it (where it leads is unknown).
    assert greedy_value(task, learner, 0, 2) == 0.0
    learner.update(1, 1, 1.0, 0, True)
    assert greedy_value(task, learner, 0, 2) == 1.0 == optimistic_value(task, learner, 0, 2)


def test_long_periods_are_extrapolated_exactly(monkeypatch):
    import arlkit.modelfree.episode_values as ev

    problem = make_problem("random-mdp:seed=2,steps=5000")
    agent = make_agent_config("first-n").build(problem.task(), 0)
    rng = np.random.default_rng(0)
    s = 0
    for t in range(300):  # some evidence: queried and unqueried steps on the true MDP
        q, a = agent.act(t, s)
        out = problem.step(t, s, q, a, rng)
        agent.observe(t, s, (q, a), out.observed_reward, out.next_state, False)
        s = out.next_state
    task, learner = problem.task(), agent.learner
    fast = [f(task, learner, 0, 2000) for f in (optimistic_value, greedy_value)]
    monkeypatch.setattr(ev, "_CONVERGED", -1.0)  # never extrapolate: all 2000 iterations
    slow = [f(task, learner, 0, 2000) for f in (optimistic_value, greedy_value)]
    assert fast == pytest.approx(slow, rel=1e-9)
    assert 0.0 < slow[1] <= slow[0] <= 2000.0


def test_mcch_stops_at_an_episode_start_and_then_exploits_fixed_values():
    cases = [(late_fork(), ("mcch", "mcch:mu=25,epsilon=0.3", "mcch:mu=60", "mcch:mu=0.5")),
             (early_fork(), ("mcch", "mcch:mu=5")),
             (make_problem("late-fork:n=5,transitions=unknown", episodes=30), ("mcch",))]
    for problem, specs in cases:
        L = problem.steps_per_episode
        for spec in specs:
            for seed in range(4):
                rec = Recorder()
                res = run(problem, make_agent_config(spec), seed=seed, observers=[rec])
                summary = res.extra["query_heuristic"]
                q = res.queried
                k = int(q.sum())
                assert q[:k].all() and not q[k:].any()  # whole episodes of queries, then none
                assert k % L == 0
                if not summary["stopped"]:
                    assert k == problem.horizon
                    continue
                assert summary["stop_step"] == k and summary["stop_episode"] == k // L
                final_q = res.extra["q_values"]
                for t in range(k, problem.horizon):
                    info = rec.infos[t]
                    assert not info["explored"]
                    assert info["q_values"] == final_q[res.states[t]]
                    assert info["q_values"][res.actions[t]] == max(info["q_values"])
                taken = set(zip(res.states[:k].tolist(), res.actions[:k].tolist()))
                for s, row in enumerate(final_q):
                    for a, v in enumerate(row):
                        if (s, a) not in taken:
                            assert v == 0.0


def test_mcch_in_a_run_of_one_episode_decides_every_period():
    problem = make_problem("random-mdp:seed=3")  # 100 steps, one episode: period 5
    for spec, period in (("mcch", 5), ("mcch:period=10", 10), ("mcch:mu=2", 5)):
        res = run(problem, make_agent_config(spec), seed=0)
        summary = res.extra["query_heuristic"]
        assert summary["period"] == period
        k = res.queries
        assert res.queried[:k].all() and not res.queried[k:].any() and k % period == 0
    with pytest.raises(ConfigError, match="period applies to a run of one episode"):
        run(late_fork(), make_agent_config("mcch:period=3"), seed=0)


def test_mcch_beats_random_on_late_and_early_fork():
    late = late_fork()
    rand = mean_return(late, "random")
    # Measured over these 20 seeds with the default mu = 40: 25.2 (SD 1.7; 8.25 queries:
    # one episode if the first arm pays, else two) against random 15.25 (SD 1.86). The SE of
    # the difference is 0.57, so the margin 7 is 5 SEs below the gap of 10.
    assert mean_return(late, "mcch") > rand + 7.0
    early = early_fork()
    rand = mean_return(early, "random")
    # On Early Fork the default stops after one episode when the first chain looks good
    # enough (21.5, SD 5.9): above the paper's mean minus SD (22.8 - 10 = 12.8; our SE 1.3),
    # below random (23.9). With the mu that per-row tuning picks (5, from 'arlkit reproduce
    # tune', as the paper tuned MCCH per row): 25.4 (SD 2.6) against random 23.92 (SD 1.05);
    # the SE of the difference is 0.63, so the margin 0.3 is 1.9 SEs below the gap of 1.49.
    assert mean_return(early, "mcch") > 12.8
    assert mean_return(early, "mcch:mu=5") > rand + 0.3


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
