"""The exact solver with categorical rewards (counts per level), against an independent brute
force over histories, and equal to the Beta-Bernoulli solution on two levels.

The brute force shares nothing with arlkit.exact: it walks full histories in plain Python,
computes each predictive from the history's own level counts (the Dirichlet-multinomial), and
knows nothing of count tables, keys or reductions.
"""

from __future__ import annotations

import numpy as np
import pytest

from arlkit import ARLProblem, make_agent_config, make_problem, run
from arlkit.belief import CategoricalRewardBelief, RewardBelief, TransitionBelief
from arlkit.cli import main
from arlkit.exact import build_model, solve

LEVELS = (-1.0, 0.5, 2.0)


class _Brute:
    """Expectimax over histories ``(s, i, a, observed level or None, s')`` of the
    Bayes-adaptive problem with Dirichlet(``prior[s, a]``) beliefs over each pair's levels."""

    def __init__(self, problem, prior):
        self.p = problem
        self.prior = np.asarray(prior, dtype=float)
        self.levels = problem.reward_distribution()[0]
        self.cost = 0.0 if problem.regular_rl else problem.query_cost

    def predictive(self, hist, s, a):
        counts = self.prior[s, a].copy()
        for hs, _i, ha, k, _s2 in hist:
            if (hs, ha) == (s, a) and k is not None:
                counts[k] += 1
        return counts / counts.sum()

    def q(self, t, s, hist, i, a):
        p = self.predictive(hist, s, a)
        value = float(p @ self.levels[s, a]) - (self.cost if i == 1 else 0.0)
        if t + 1 == self.p.horizon:
            return value
        end = (t + 1) % self.p.steps_per_episode == 0
        nexts = [(self.p.start_state, 1.0)] if end else [
            (s2, pr) for s2, pr in enumerate(self.p.transitions[s, a]) if pr > 0]
        for s2, pr in nexts:
            if i == 1 or self.p.regular_rl:
                value += sum(pr * p[k] * self.v(t + 1, s2, hist + ((s, i, a, k, s2),)) for k in range(len(p)))
            else:
                value += pr * self.v(t + 1, s2, hist + ((s, i, a, None, s2),))
        return value

    def v(self, t, s, hist=()):
        rows = (1,) if self.p.regular_rl else (0, 1)
        return max(self.q(t, s, hist, i, a) for i in rows for a in range(int(self.p.num_actions[s])))


def _solve(problem, prior, reduce=True):
    task = problem.task()
    rewards = CategoricalRewardBelief.dirichlet(task, prior)
    return solve(build_model(task, rewards, TransitionBelief.known_transitions(task), reduce=reduce))


def _bandit(horizon, cost=0.3):
    probs = np.array([[[0.2, 0.5, 0.3], [0.6, 0.0, 0.4]]])
    return ARLProblem(num_actions=[2], transitions=np.ones((1, 2, 1)), reward_levels=LEVELS, reward_probs=probs,
                      episode_length=1, horizon=horizon, query_cost=cost, transitions_known=True, name="cat-bandit")


def _mdp(horizon=4, regular_rl=False):
    probs = np.zeros((2, 2, 3))
    probs[:, :] = (0.3, 0.4, 0.3)
    return ARLProblem(num_actions=[2, 1], transitions=[[[0.6, 0.4], [0.1, 0.9]], [[1.0, 0.0], [1.0, 0.0]]],
                      reward_levels=LEVELS, reward_probs=probs, episode_length=2, horizon=horizon, query_cost=0.2,
                      regular_rl=regular_rl, transitions_known=True, name="cat-mdp")


@pytest.mark.parametrize("reduce", [True, False])
@pytest.mark.parametrize("prior", [0.5, [1.0, 0.3, 2.0], [[[0.4, 1.5, 0.7], [2.0, 0.5, 0.5]]]])
def test_bandit_against_brute_force(prior, reduce):
    problem = _bandit(horizon=4)
    prior_table = np.broadcast_to(np.asarray(prior, dtype=float), (1, 2, 3))
    sol = _solve(problem, prior, reduce)
    assert sol.prior_value == pytest.approx(_Brute(problem, prior_table).v(0, 0), abs=1e-12)


@pytest.mark.parametrize("regular_rl", [False, True])
def test_mdp_against_brute_force(regular_rl):
    # Two states; state 1 has one action (decision-irrelevant with reduce: its prior mean stands).
    problem = _mdp(horizon=4, regular_rl=regular_rl)
    prior = np.broadcast_to(np.array([0.5, 1.0, 0.7]), (2, 2, 3))
    brute = _Brute(problem, prior).v(0, 0)
    for reduce in (True, False):
        assert _solve(problem, prior, reduce).prior_value == pytest.approx(brute, abs=1e-12)


def test_two_levels_give_the_beta_bernoulli_solution_exactly():
    # A categorical belief with the levels (0, scale) and Dirichlet (beta, alpha) is the
    # Beta-Bernoulli belief: the same V* at every belief (as sets, the counts in each
    # layout's own order), the same forward evaluation.
    problem = make_problem("bandit:p=0.3;0.6", episodes=12)
    task = problem.task()
    known = TransitionBelief.known_transitions(task)
    beta = solve(build_model(task, RewardBelief.beta_bernoulli(task, 1.5, 0.5), known))
    cat = solve(build_model(task, CategoricalRewardBelief.dirichlet(task, [0.5, 1.5]), known))
    assert cat.num_states == beta.num_states
    assert cat.prior_value == beta.prior_value
    assert sorted(cat.values.tolist()) == pytest.approx(sorted(beta.values.tolist()), abs=1e-13)
    fb, fc = beta.evaluate(problem.reward_means), cat.evaluate(problem.reward_means)
    assert fc.expected_return == pytest.approx(fb.expected_return, abs=1e-12)
    assert fc.expected_queries == pytest.approx(fb.expected_queries, abs=1e-12)


def test_forward_evaluation_against_simulation():
    # The exact expected return of the Bayes policy on the true level probabilities, against
    # 400 seeded runs of the agent (SD of a run's return about 2.5: the SE is about 0.13, and
    # 4 SEs is the bound).
    problem = _bandit(horizon=8)
    sol = _solve(problem, 0.5)
    fwd = sol.evaluate(problem.reward_probs)
    agent = make_agent_config("bayes-optimal:reward_prior=0.5")
    returns = [run(problem, agent, seed=s).total_return for s in range(400)]
    assert abs(np.mean(returns) - fwd.expected_return) < 4 * np.std(returns) / np.sqrt(400)


def test_bayes_optimal_on_a_categorical_bandit_from_the_cli(capsys):
    assert main(["run", "--env", "categorical-bandit:trials=10", "--agent", "bayes-optimal", "--json"]) == 0
    assert '"steps": 10' in capsys.readouterr().out
