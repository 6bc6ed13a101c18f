"""The exact Bayes-optimal solver (arlkit.exact) against closed forms and independent brute force.

The brute-force solvers here share nothing with arlkit.exact: they walk full histories in
plain Python, keep no count tables, and know nothing of the reductions (exchangeable arms,
decision-irrelevant pairs) or of the key encoding.
"""

import itertools

import attrs
import numpy as np
import pytest

import arlkit
from arlkit.belief import RewardBelief, TransitionBelief
from arlkit.environments import bandit, early_fork, late_fork
from arlkit.exact import build_model, solve
from arlkit.problem import ARLProblem
from arlkit.value_iteration import optimal_expected_return


def _solve(problem, alpha=0.5, beta=0.5, reduce=True, max_states=5_000_000, dense=None):
    task = problem.task()
    rewards = RewardBelief.beta_bernoulli(task, alpha, beta)
    model = build_model(task, rewards, TransitionBelief.known_transitions(task), reduce=reduce, budget=max_states)
    return solve(model, max_states=max_states, dense=dense)


# --- independent brute force over histories ------------------------------------------------
class _Brute:
    """The Bayes-adaptive ARL problem on full histories. A history is the tuple of
    ``(s, i, a, observed reward or None, next state)`` of every step so far."""

    def __init__(self, problem, alpha, beta):
        self.p = problem
        S, A = problem.num_states, problem.max_actions
        self.alpha = np.broadcast_to(np.asarray(alpha, dtype=float), (S, A))
        self.beta = np.broadcast_to(np.asarray(beta, dtype=float), (S, A))
        self.cost = 0.0 if problem.regular_rl else problem.query_cost

    def decisions(self, s):
        rows = (1,) if self.p.regular_rl else (0, 1)
        return [(i, a) for i in rows for a in range(int(self.p.num_actions[s]))]

    def predictive(self, hist, s, a):
        ns = sum(1 for (hs, _i, ha, r, _s2) in hist if (hs, ha) == (s, a) and r is not None and r > 0)
        nf = sum(1 for (hs, _i, ha, r, _s2) in hist if (hs, ha) == (s, a) and r is not None and r == 0)
        return (self.alpha[s, a] + ns) / (self.alpha[s, a] + self.beta[s, a] + ns + nf)

    def children(self, t, s, i, a, hist):
        """``[(probability given the history, next history, next state)]``."""
        p = self.predictive(hist, s, a)
        end = (t + 1) % self.p.steps_per_episode == 0 or t + 1 == self.p.horizon
        nexts = [(self.p.start_state, 1.0)] if end else [
            (s2, pr) for s2, pr in enumerate(self.p.transitions[s, a]) if pr > 0]
        out = []
        for s2, pr in nexts:
            if i == 1 or self.p.regular_rl:
                out.append((pr * p, hist + ((s, i, a, 1.0, s2),), s2))
                out.append((pr * (1 - p), hist + ((s, i, a, 0.0, s2),), s2))
            else:
                out.append((pr, hist + ((s, i, a, None, s2),), s2))
        return out

    def step_reward(self, hist, s, i, a):
        return self.p.reward_scale[s, a] * self.predictive(hist, s, a) - (self.cost if i == 1 else 0.0)

    # Expectimax: the value of the best history-dependent policy.
    def q(self, t, s, hist, i, a):
        g = self.p.discount
        return self.step_reward(hist, s, i, a) + g * sum(
            pr * self.v(t + 1, s2, h2) for pr, h2, s2 in self.children(t, s, i, a, hist))

    def v(self, t, s, hist):
        if t == self.p.horizon:
            return 0.0
        return max(self.q(t, s, hist, i, a) for i, a in self.decisions(s))

    # Literal enumeration of every deterministic history-dependent policy.
    def policies(self, t, s, hist):
        if t == self.p.horizon:
            yield {}
            return
        for i, a in self.decisions(s):
            subs = [list(self.policies(t + 1, s2, h2)) for _pr, h2, s2 in self.children(t, s, i, a, hist)]
            for combo in itertools.product(*subs):
                pol = {hist: (i, a)}
                for sub in combo:
                    pol.update(sub)
                yield pol

    def policy_value(self, pol, t, s, hist):
        if t == self.p.horizon:
            return 0.0
        i, a = pol[hist]
        return self.step_reward(hist, s, i, a) + self.p.discount * sum(
            pr * self.policy_value(pol, t + 1, s2, h2) for pr, h2, s2 in self.children(t, s, i, a, hist))

    def best_over_all_policies(self):
        values = [self.policy_value(pol, 0, self.p.start_state, ()) for pol in
                  self.policies(0, self.p.start_state, ())]
        return max(values), len(values)


def _tiny_mdp(regular_rl=False, episode_length=None, discount=1.0, horizon=4, cost=0.2):
    return ARLProblem(num_actions=[2, 2], transitions=[[[0.7, 0.3], [0.2, 0.8]], [[0.5, 0.5], [1.0, 0.0]]],
                      reward_means=[[0.3, 0.6], [0.5, 0.9]], reward_scale=[[1.0, 0.5], [2.0, 1.0]],
                      episode_length=episode_length, horizon=horizon, discount=discount, query_cost=cost,
                      regular_rl=regular_rl, transitions_known=True, name="tiny")


# --- closed forms ----------------------------------------------------------------------------
@pytest.mark.parametrize("cost", [0.5, 0.0])
def test_one_trial_does_not_query_and_is_worth_one_half(cost):
    sol = _solve(bandit(trials=1, query_cost=cost))
    assert sol.prior_value == pytest.approx(0.5, abs=1e-15)
    i, a, v, q = sol.decision(0, 0)
    # Nothing is left to learn for: Q(0, a) = 0.5 and Q(1, a) = 0.5 - c; with c = 0 the tie
    # goes to no query, then to the lowest action.
    assert (i, a) == (0, 0) and v == pytest.approx(0.5)
    np.testing.assert_allclose(q, [[0.5, 0.5], [0.5 - cost, 0.5 - cost]], atol=1e-15)


@pytest.mark.parametrize("cost", [0.0, 0.05, 0.5])
@pytest.mark.parametrize("prior", [((0.5, 0.5), (0.5, 0.5)), ((1.0, 2.0), (2.0, 1.0))])
def test_two_arm_bandit_three_trials_equals_the_best_of_all_3280_policies(cost, prior):
    alpha = np.array([[prior[0][0], prior[1][0]]])
    beta = np.array([[prior[0][1], prior[1][1]]])
    problem = bandit(trials=3, query_cost=cost)
    best, count = _Brute(problem, alpha, beta).best_over_all_policies()
    assert count == 3280  # N(1) = 4, N(t+1) = 2 N(t) + 2 N(t)^2
    for reduce in (True, False):
        assert _solve(problem, alpha, beta, reduce=reduce).prior_value == pytest.approx(best, abs=1e-12)


@pytest.mark.parametrize("cost", [0.0, 0.1, 0.5])
def test_late_fork_one_episode_equals_the_best_of_all_policies(cost):
    problem = late_fork(n=1, episodes=1, fork_means=(0.2, 0.7), query_cost=cost)
    best, count = _Brute(problem, 0.5, 0.5).best_over_all_policies()
    assert count == 20
    for reduce in (True, False):
        assert _solve(problem, reduce=reduce).prior_value == pytest.approx(best, abs=1e-12)


_EXPECTIMAX_CASES = {
    "late-fork N=1, 2 episodes": (late_fork(n=1, episodes=2, query_cost=0.05), 0.5, 0.5),
    "late-fork N=1, 3 episodes": (late_fork(n=1, episodes=3, query_cost=0.2), 0.5, 0.5),
    "3-arm bandit, 4 trials": (bandit((0.2, 0.5, 0.8), trials=4, query_cost=0.05),
                               np.array([[0.5, 0.5, 1.0]]), np.array([[0.5, 0.5, 3.0]])),
    "early-fork N=2, 2 episodes": (early_fork(n=2, episodes=2, query_cost=0.02), 0.5, 0.5),
    "stochastic MDP": (_tiny_mdp(), 1.0, 1.0),
    "stochastic MDP, episodes of 2, discount 0.9": (_tiny_mdp(episode_length=2, discount=0.9, cost=0.05), 0.5, 0.5),
    "regular RL stochastic MDP": (_tiny_mdp(regular_rl=True), 0.5, 0.5),
    "regular RL late-fork N=1": (attrs.evolve(late_fork(n=1, episodes=3), regular_rl=True), 0.5, 0.5),
}


@pytest.mark.parametrize("name", list(_EXPECTIMAX_CASES))
def test_value_and_root_q_equal_expectimax_over_histories(name):
    problem, alpha, beta = _EXPECTIMAX_CASES[name]
    brute = _Brute(problem, alpha, beta)
    s0 = problem.start_state
    want_q = np.full((2, problem.max_actions), np.nan)
    for i, a in brute.decisions(s0):
        want_q[i, a] = brute.q(0, s0, (), i, a)
    for reduce in (True, False):
        sol = _solve(problem, alpha, beta, reduce=reduce)
        assert sol.prior_value == pytest.approx(brute.v(0, s0, ()), abs=1e-12)
        np.testing.assert_allclose(sol.q_values(0, s0), want_q, atol=1e-12)


def test_the_reduced_late_fork_drops_the_unavoidable_steps_and_keeps_the_fork():
    model = build_model(*_task_and_prior(late_fork(n=2, episodes=3)), reduce=True)
    assert model.counted == ((2, 0), (2, 1)) and model.prior_pairs == ((0, 0), (1, 0))
    assert model.groups == ((0, 2),)  # the fork's two actions are exchangeable
    full = build_model(*_task_and_prior(late_fork(n=2, episodes=3)), reduce=False)
    assert len(full.counted) == 4 and full.groups == ()
    # Early Fork's chains follow a choice, so their pairs are learned; no pair is exchangeable.
    ef = build_model(*_task_and_prior(early_fork(n=3, episodes=2)), reduce=True)
    assert len(ef.counted) == 6 and ef.prior_pairs == () and ef.groups == ()


def _task_and_prior(problem, alpha=0.5, beta=0.5):
    task = problem.task()
    return task, RewardBelief.beta_bernoulli(task, alpha, beta), TransitionBelief.known_transitions(task)


def test_a_point_mass_prior_gives_the_value_iteration_optimum_and_never_queries():
    problem = late_fork(n=2, episodes=4, fork_means=(0.3, 0.7))
    means = problem.reward_means.copy()
    means[:2, 0] = 0.2  # Beta(K m, K (1 - m)) needs 0 < m < 1
    problem = attrs.evolve(problem, reward_means=means)
    K = 1e7
    alpha, beta = np.maximum(K * means, 1e-3), np.maximum(K * (1 - means), 1e-3)
    for reduce in (True, False):
        sol = _solve(problem, alpha, beta, reduce=reduce)
        # The posterior moves by about 1/K per observation: the value of information is that small.
        assert sol.prior_value == pytest.approx(optimal_expected_return(problem), abs=1e-5)
        for t in range(problem.horizon):
            assert not sol.layer(t)[2].any(), f"a query at step {t}"
        fwd = sol.evaluate(problem.reward_means)
        assert fwd.expected_queries == 0.0
        assert fwd.expected_return == pytest.approx(optimal_expected_return(problem), abs=1e-9)


def test_prefix_property_on_the_bandit_over_every_belief_of_twenty_trials():
    """Once the Bayes policy does not query at a belief, it never queries again: not
    querying leaves the counts as they are, so the only later beliefs reachable from (t, c)
    are (t', c); at each of them the policy must not query either."""
    T = 20
    sol = _solve(bandit(trials=T))
    queried_somewhere = 0
    previous = None
    for t in range(T):
        _states, counts, query, _action, _values = sol.layer(t)
        decision = {tuple(c): int(q) for c, q in zip(counts.tolist(), query.tolist())}
        queried_somewhere += sum(decision.values())
        if previous is not None:
            for c, q in previous.items():
                if q == 0:
                    assert decision[c] == 0, f"queries at t={t}, counts {c} after not querying at t={t - 1}"
        previous = decision
    assert queried_somewhere > 0 and sol.decision(0, 0)[0] == 1  # not vacuous: it queries first


def test_symmetry_swapping_identical_arms_leaves_the_value_unchanged():
    problem = bandit((0.3, 0.3, 0.6), trials=8, query_cost=0.1)
    alpha = np.array([[1.0, 1.0, 2.0]])
    beta = np.array([[2.0, 2.0, 1.0]])
    on, off = _solve(problem, alpha, beta, reduce=True), _solve(problem, alpha, beta, reduce=False)
    assert on.num_states < off.num_states
    assert on.prior_value == pytest.approx(off.prior_value, abs=1e-12)
    q = on.q_values(0, 0)
    np.testing.assert_allclose(q[:, 0], q[:, 1], atol=1e-12)  # arms 0 and 1 are the same arm
    np.testing.assert_allclose(q, off.q_values(0, 0), atol=1e-12)
    # Relabelling the arms (priors with them) changes nothing.
    for perm in ([1, 0, 2], [2, 0, 1], [0, 2, 1]):
        p2 = bandit(tuple(np.array(problem.reward_means[0])[perm]), trials=8, query_cost=0.1)
        sol = _solve(p2, alpha[:, perm], beta[:, perm], reduce=True)
        assert sol.prior_value == pytest.approx(on.prior_value, abs=1e-12)
        np.testing.assert_allclose(sol.q_values(0, 0), q[:, perm], atol=1e-12)  # arm k is old arm perm[k]
    # At a belief where the two identical arms differ, swapping their counts swaps their Q.
    c = np.array([2, 0, 0, 1, 0, 0])
    swapped = np.array([0, 1, 2, 0, 0, 0])
    qa, qb = on.q_values(3, 0, c), on.q_values(3, 0, swapped)
    np.testing.assert_allclose(qa[:, [1, 0, 2]], qb, atol=1e-12)
    np.testing.assert_allclose(qa, off.q_values(3, 0, c), atol=1e-12)


def test_dense_tables_and_binary_search_give_identical_values():
    for problem in (bandit(trials=25), late_fork(n=2, episodes=6, query_cost=0.1), _tiny_mdp(horizon=6)):
        a, b = _solve(problem, dense=True), _solve(problem, dense=False)
        assert np.array_equal(a.keys, b.keys) and np.array_equal(a.values, b.values)


@pytest.mark.parametrize("problem", [bandit(trials=12), bandit((0.1, 0.5, 0.9), trials=6),
                                     late_fork(n=2, episodes=5), early_fork(n=2, episodes=3),
                                     _tiny_mdp(horizon=6), _tiny_mdp(regular_rl=True, horizon=6)],
                         ids=["bandit", "3-arm bandit", "late-fork", "early-fork", "mdp", "regular-rl mdp"])
def test_the_state_estimate_bounds_the_enumeration_and_is_exact_for_bandits(problem):
    for reduce in (True, False):
        sol = _solve(problem, reduce=reduce)
        assert sol.model.estimate_complete and sol.model.estimate >= sol.num_states
        if problem.num_states == 1:
            assert sol.model.estimate == sol.num_states
    # Without the symmetry, the two-arm bandit has C(T + 4, 5) beliefs over T trials.
    assert _solve(bandit(trials=12), reduce=False).num_states == 4368  # C(16, 5)


def test_forward_evaluation_averages_to_the_prior_value_over_prior_draws():
    """E over theta ~ prior of the Bayes policy's exact expected return on theta is V*(prior)
    (the tower rule). 4000 fixed draws; the bound is 4 standard errors of their mean."""
    rng = np.random.default_rng(7)
    for problem, n in ((bandit(trials=10), 4000), (late_fork(n=2, episodes=4, query_cost=0.1), 4000)):
        sol = _solve(problem)
        avail = problem.available_mask()
        returns = []
        for _ in range(n):
            means = np.where(avail, rng.beta(0.5, 0.5, size=avail.shape), 0.0)
            returns.append(sol.evaluate(means).expected_return)
        returns = np.array(returns)
        se = returns.std(ddof=1) / np.sqrt(n)
        assert abs(returns.mean() - sol.prior_value) < 4 * se, (returns.mean(), sol.prior_value, se)
        assert se < 0.1  # the check has teeth


def test_the_bayes_policy_on_the_papers_bandit():
    sol = _solve(bandit((0.2, 0.8), trials=10))
    fwd = sol.evaluate(np.array([[0.2, 0.8]]))
    # It queries only at the start (a prefix), never after a step without a query.
    nz = np.flatnonzero(fwd.query_prob > 1e-12)
    assert nz.size and np.array_equal(nz, np.arange(nz.size))
    assert fwd.expected_queries == pytest.approx(fwd.query_prob.sum())
    assert 2.0 < fwd.expected_return < 8.0


# --- the agent ---------------------------------------------------------------------------------
def test_agent_acts_on_its_own_counts_and_reports_the_exact_q():
    problem = bandit(trials=15)
    config = arlkit.make_agent_config("bayes-optimal")
    agent = config.build(problem.task(), seed=0)
    assert config.build(problem.task(), seed=1).solution is agent.solution  # solved once
    decision, info = agent.action_info(0, 0)
    assert agent.act(0, 0) == decision
    assert info["q_exact"].shape == (2, 2) and np.array_equal(info["q_exact"], info["root_q"])
    assert info["value"] == pytest.approx(agent.solution.prior_value)
    assert info["value"] == pytest.approx(np.nanmax(info["q_exact"]))
    rng = np.random.default_rng(0)
    queries = 0
    for t in range(problem.horizon):
        decision, info = agent.action_info(t, 0)
        out = problem.step(t, 0, decision.query, decision.action, rng)
        agent.observe(t, 0, decision, out.observed_reward, out.next_state, out.episode_end)
        queries += decision.query
        assert agent.counts.sum() == queries  # one count per observed reward, none otherwise
        np.testing.assert_allclose(info["q_exact"], agent.solution.q_values(t, 0, info["counts"]))
    assert queries >= 1
    result = arlkit.run(problem, config, seed=3)
    assert result.queries == int(result.queried.sum()) and result.extra["belief_states"] == agent.solution.num_states


def test_regular_rl_agent_values_match_with_and_without_the_reductions():
    """In regular RL every reward is seen, including Late Fork's unavoidable steps, whose
    counts the reduced solver drops: the agent adds their effect back exactly."""
    problem = attrs.evolve(late_fork(n=1, episodes=4, fork_means=(0.3, 0.6)), regular_rl=True)
    on = arlkit.make_agent_config("bayes-optimal").build(problem.task(), 0)
    off = arlkit.make_agent_config("bayes-optimal:reduce=false").build(problem.task(), 0)
    rng = np.random.default_rng(1)
    state = 0
    for t in range(problem.horizon):
        d_on, i_on = on.action_info(t, state)
        d_off, i_off = off.action_info(t, state)
        assert d_on == d_off and not d_on.query
        assert i_on["value"] == pytest.approx(i_off["value"], abs=1e-12)
        np.testing.assert_allclose(i_on["q_exact"], i_off["q_exact"], atol=1e-12)
        out = problem.step(t, state, False, d_on.action, rng)
        on.observe(t, state, d_on, out.observed_reward, out.next_state, out.episode_end)
        off.observe(t, state, d_off, out.observed_reward, out.next_state, out.episode_end)
        state = out.next_state
    assert on._prior_counts.sum() == 4  # the unavoidable step, seen once per episode


def test_the_agent_takes_the_planners_prior_keys():
    problem = bandit(trials=6, query_cost=0.1)
    sol = arlkit.make_agent_config("bayes-optimal:reward_alpha=2,reward_beta=1").solution(problem.task())
    assert sol.prior_value == pytest.approx(_solve(problem, 2.0, 1.0).prior_value, abs=1e-12)
    assert sol.prior_value != pytest.approx(_solve(problem).prior_value)


# --- refusals ----------------------------------------------------------------------------------
def _one_line_error(capsys, argv):
    from arlkit.cli import main

    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    return err


def test_a_problem_past_the_budget_is_refused_with_one_line(capsys):
    err = _one_line_error(capsys, ["run", "--env", "bandit", "--agent", "bayes-optimal:max_states=1000",
                                   "--episodes", "30"])
    assert "max_states=1,000" in err and "up to 139,808 belief states" in err
    err = _one_line_error(capsys, ["run", "--env", "bandit", "--agent", "bayes-optimal", "--episodes", "200"])
    assert "up to 1,401,346,720 belief states" in err and "max_states=5,000,000" in err


def test_unknown_transitions_are_refused_naming_what_is_supported(capsys):
    err = _one_line_error(capsys, ["run", "--env", "late-fork:n=2,transitions=unknown", "--agent", "bayes-optimal"])
    assert "transitions" in err and "supported: k-armed bandits" in err


def test_the_two_arm_bandit_at_fifty_trials_fits_the_default_budget():
    model = build_model(*_task_and_prior(bandit(trials=50)), reduce=True, budget=5_000_000)
    assert model.estimate == 1_584_180 and model.estimate <= 5_000_000
    full = build_model(*_task_and_prior(bandit(trials=50)), reduce=False, budget=5_000_000)
    assert full.estimate == 3_162_510  # C(54, 5)


def test_a_loose_bound_over_the_budget_is_checked_by_enumeration(capsys):
    """Early Fork's bound is about 3x its reachable beliefs (160,452 against 52,524 over six
    episodes): over the budget, the solver counts the real ones, stopping at the budget."""
    config = arlkit.make_agent_config("bayes-optimal:max_states=100000")
    task = arlkit.make_problem("early-fork:n=2", episodes=6).task()
    sol = config.solution(task)
    assert sol.model.estimate == 160_452 and sol.num_states == 52_524
    err = _one_line_error(capsys, ["run", "--env", "early-fork:n=2", "--episodes", "6", "--agent",
                                   "bayes-optimal:max_states=40000"])
    assert "more than 40,000 reachable belief states" in err and "the bound is 160,452" in err


def test_the_readme_table_is_what_the_script_prints_and_the_script_agrees_with_the_solver():
    import re
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, str(root / "scripts" / "bayes_table.py"), "--horizons", "5,10,15"],
                         capture_output=True, text=True, timeout=300, cwd=root)
    assert out.returncode == 0, out.stderr
    rows = {int(line.split("|")[1]): line for line in out.stdout.splitlines() if re.match(r"\| \d+ \|", line)}
    assert sorted(rows) == [5, 10, 15]
    for T, line in rows.items():
        cells = [c.strip() for c in line.strip("|").split("|")]
        sol = _solve(bandit(trials=T))
        fwd = sol.evaluate(np.array([[0.2, 0.8]]))
        swapped = sol.evaluate(np.array([[0.8, 0.2]]))
        assert float(cells[1]) == pytest.approx(sol.prior_value, abs=5e-4)
        assert float(cells[2]) == pytest.approx(fwd.expected_return, abs=5e-4)
        assert float(cells[3]) == pytest.approx(fwd.expected_queries, abs=5e-4)
        assert float(cells[4]) == pytest.approx(swapped.expected_return, abs=5e-4)
        assert float(cells[6]) == pytest.approx(0.8 * T - 1.5)
        assert int(cells[7].replace(",", "")) == sol.num_states
    # docs/quality.md shows the same rows (all of them were printed by the same script).
    page = (root / "docs" / "quality.md").read_text()
    start = page.index("## Ground truth: the Bayes-optimal policy\n")
    end = page.find("\n## ", start + 1)
    section = page[start:end if end >= 0 else None]
    for line in rows.values():
        assert line in section.splitlines(), f"docs/quality.md row differs from the script: {line}"


def test_bandit_values_against_two_explicit_policies():
    """Never querying earns 0.5 per trial under Beta(0.5, 0.5); querying arm 0 once, then
    keeping it if it paid (posterior mean 0.75) and switching for good if not (0.5), earns
    0.5 - 0.5 + (T - 1)(0.5 * 0.75 + 0.5 * 0.5) = 0.625 (T - 1). V* is at least both, and
    the solver finds these are optimal up to T = 23 (one query pays from T = 6 on)."""
    for T in range(1, 41):
        v = _solve(bandit(trials=T)).prior_value
        best_simple = max(0.5 * T, 0.625 * (T - 1))
        assert v >= best_simple - 1e-12
        if T <= 23:
            assert v == pytest.approx(best_simple, abs=1e-12)
        else:
            assert v > best_simple + 1e-3  # more queries pay
