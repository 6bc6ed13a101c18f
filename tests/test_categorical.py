"""Categorical rewards: the problem model, environments, problem files, the `categorical`
Dirichlet belief (exact conjugate updates against closed forms), and the agents that use
expected rewards (model-free learners, PSRL, optimism, value iteration)."""

from __future__ import annotations

import json
import math

import attrs
import numpy as np
import pytest

from arlkit import ARLProblem, make_agent_config, make_problem, run
from arlkit.agents.base import build_belief
from arlkit.belief import CategoricalRewardBelief, RewardBelief
from arlkit.cli import main
from arlkit.errors import ConfigError
from arlkit.registry import get_registry
from arlkit.value_iteration import finite_horizon_q, optimal_expected_return

LEVELS = (-10.0, -1.0, 20.0)


def chain_problem(**kw) -> ARLProblem:
    """Two states, two actions in state 0 and one in state 1; Taxi's levels."""
    trans = np.zeros((2, 2, 2))
    trans[0, :, 1] = 1.0
    trans[1, 0, 0] = 1.0
    probs = np.zeros((2, 2, 3))
    probs[0, 0] = (0.0, 1.0, 0.0)   # a sure -1
    probs[0, 1] = (0.5, 0.0, 0.5)   # -10 or 20: mean 5
    probs[1, 0] = (0.1, 0.6, 0.3)   # mean -1 - 0.6 + 6 = 4.4
    base = dict(num_actions=[2, 1], transitions=trans, reward_levels=LEVELS, reward_probs=probs,
                episode_length=2, horizon=20)
    base.update(kw)
    return ARLProblem(**base)


# --- the problem model -----------------------------------------------------------------------------
def test_expected_rewards_and_the_bernoulli_view():
    p = chain_problem()
    assert p.categorical and p.num_reward_levels == 3
    np.testing.assert_allclose(p.expected_rewards(), [[-1.0, 5.0], [4.4, 0.0]])
    np.testing.assert_array_equal(p.reward_scale, [[20.0, 20.0], [20.0, 0.0]])  # the largest level; 0 absent
    assert p.reward_means is None
    # Value iteration plans with the expected rewards: action 1 then the forced step, per episode.
    assert optimal_expected_return(p) == pytest.approx(10 * (5.0 + 4.4))
    # A Bernoulli problem in the categorical form: levels (0, scale), probabilities (1 - m, m).
    b = make_problem("early-fork:n=3")
    levels, probs = b.reward_distribution()
    np.testing.assert_array_equal(levels[..., 1], b.reward_scale)
    np.testing.assert_array_equal(probs[..., 1], b.reward_means)
    assert b.task().reward_levels.shape == (5, 2, 2) and not b.task().categorical_rewards


def test_step_draws_each_level_with_its_probability():
    p = chain_problem()
    rng = np.random.default_rng(3)
    draws = np.array([p.step(1, 1, True, 0, rng).reward for _ in range(20_000)])
    assert set(np.unique(draws)) <= set(LEVELS)
    # Frequencies within 4 binomial SEs (SE <= sqrt(0.25 / 20000) = 0.0035).
    for level, prob in zip(LEVELS, (0.1, 0.6, 0.3)):
        assert abs((draws == level).mean() - prob) < 4 * math.sqrt(prob * (1 - prob) / draws.size)
    out = p.step(0, 0, False, 1, rng)
    assert out.observed_reward is None and out.reward in (-10.0, 20.0)


@pytest.mark.parametrize("change, match", [
    ({"reward_probs": None}, r"categorical rewards need both reward_levels and reward_probs"),
    ({"reward_means": np.zeros((2, 2))}, r"give reward_means .* or reward_levels and reward_probs .*, not both"),
    ({"reward_levels": (1.0, 1.0, 2.0)}, r"reward_levels\[0\]\[0\] must be distinct values \(or all the same\), got \[1.0, 1.0, 2.0\]"),
    ({"reward_levels": (1.0, np.inf, 2.0)}, r"reward_levels must be finite and at most 1,000,000 in size"),
    ({"reward_levels": (1.0, 2e6, 2.0)}, r"reward_levels must be finite and at most 1,000,000"),
    ({"reward_levels": np.zeros((3, 2, 3))}, r"reward_levels must have shape \[K\] or \[S, A, K\] = \[2, 2, K\]"),
    ({"reward_probs": np.full((2, 2, 2), 0.5)}, r"reward_probs must have shape \[S, A, K\] = \[2, 2, 3\]"),
    ({"reward_probs": np.full((2, 2, 3), 0.5)}, r"reward_probs: each row P\(level \| s, a\) must sum to 1; rows "
                                                r"\(s, a\) = \[\(0, 0\), \(0, 1\), \(1, 0\)\]"),
    ({"reward_scale": np.ones((2, 2))}, r"reward_scale is derived for categorical rewards"),
    ({"reward_prior": np.ones((2, 2, 2))}, r"reward_prior must have shape \[2, 2, 3\]"),
])
def test_bad_categorical_problems_name_the_field(change, match):
    with pytest.raises(ConfigError, match=match):
        chain_problem(**change)


def test_a_categorical_problem_survives_evolve():
    p = chain_problem()
    q = p.with_horizon(episodes=3, query_cost=1.0)
    assert q.horizon == 6 and q.categorical and np.array_equal(q.reward_levels, p.reward_levels)


# --- the belief: exact conjugate updates ------------------------------------------------------------
def _log_dm(counts_prior, histogram):
    """log of the Dirichlet-multinomial probability of one ordered sequence with ``histogram``
    under Dirichlet(``counts_prior``): B(alpha + n) / B(alpha)."""
    a = np.asarray(counts_prior, float)
    n = np.asarray(histogram, float)
    lb = lambda x: sum(math.lgamma(v) for v in x) - math.lgamma(sum(x))  # noqa: E731
    return lb(a + n) - lb(a)


def test_updates_are_the_conjugate_dirichlet_posterior():
    p = chain_problem()
    prior = np.array([0.5, 2.0, 1.5])
    b = CategoricalRewardBelief.dirichlet(p.task(), prior)
    rng = np.random.default_rng(0)
    seen = [p.step(1, 1, True, 0, rng).reward for _ in range(40)]
    for r in seen:
        b.update(1, 0, r)
    b.update(0, 0, None)  # the null reward teaches nothing
    hist = np.array([seen.count(v) for v in LEVELS], float)
    np.testing.assert_array_equal(b.counts[1, 0], prior + hist)
    np.testing.assert_array_equal(b.counts[0], [prior, prior])
    # The predictive of the next level is the ratio of marginal likelihoods (closed form, by
    # Gamma functions), which the posterior mean must equal.
    for k in range(3):
        e = np.eye(3)[k]
        predictive = math.exp(_log_dm(prior, hist + e) - _log_dm(prior, hist))
        assert b.probs()[1, 0, k] == pytest.approx(predictive, rel=1e-12)
    assert b.expected()[1, 0] == pytest.approx(float((b.probs()[1, 0] * np.array(LEVELS)).sum()), rel=1e-14)
    with pytest.raises(ConfigError, match=r"observed reward 3.0 of \(s, a\) = \(1, 0\) is not one of its levels"):
        b.update(1, 0, 3.0)


def test_posterior_draws_have_the_posterior_mean():
    # sample_expected draws a Dirichlet row per pair: over 20,000 draws the mean of the expected
    # reward is within 4 SEs of the closed-form posterior mean (the SD of one draw is below the
    # levels' range 30, so the SE is below 0.21).
    p = chain_problem()
    b = CategoricalRewardBelief.dirichlet(p.task(), [1.0, 3.0, 2.0])
    rng = np.random.default_rng(1)
    draws = np.array([b.sample_expected(rng)[0, 1] for _ in range(20_000)])
    assert abs(draws.mean() - b.expected()[0, 1]) < 4 * draws.std() / math.sqrt(draws.size)


def test_two_levels_are_beta_bernoulli():
    # On a Bernoulli task the categorical belief has the levels (0, scale); with the counts
    # (beta, alpha) every quantity equals the Beta-Bernoulli one, through the same updates.
    task = make_problem("early-fork:n=3,rewards=scaled").task()  # a scale of 1/3
    beta = RewardBelief.beta_bernoulli(task, 1.5, 0.5)
    cat = CategoricalRewardBelief.dirichlet(task, [0.5, 1.5])
    for s, a, r in [(0, 0, 1 / 3), (0, 0, 0.0), (1, 0, 1 / 3), (0, 1, 0.0), (0, 1, 0.0)]:
        beta.update(s, a, r)
        cat.update(s, a, r)
    np.testing.assert_array_equal(cat.counts[..., 1], beta.alpha)
    np.testing.assert_array_equal(cat.counts[..., 0], beta.beta)
    np.testing.assert_allclose(cat.expected(), beta.expected(), rtol=1e-15)
    np.testing.assert_allclose(cat.optimistic_expected(0.7), beta.optimistic_expected(0.7), rtol=1e-15)


def test_the_categorical_belief_from_specs_and_files(tmp_path):
    reg = get_registry()
    task = make_problem("categorical-bandit").task()
    b = build_belief(reg, make_agent_config("psrl"), task)  # auto: categorical
    assert isinstance(b.rewards, CategoricalRewardBelief)
    np.testing.assert_array_equal(b.rewards.counts, 0.5)
    b = build_belief(reg, make_agent_config("psrl:reward_prior=1;2;3"), task)  # K values: one per level
    np.testing.assert_array_equal(b.rewards.counts[0, 1], [1, 2, 3])
    b = build_belief(reg, make_agent_config("psrl:reward_prior=1;2;3;4;5;6"), task)  # S*A*K
    np.testing.assert_array_equal(b.rewards.counts[0], [[1, 2, 3], [4, 5, 6]])
    with pytest.raises(ConfigError, match=r"categorical: reward_prior lists 2 values; give 1 \(every pair\), "
                                          r"K = 3 \(one per reward level, the same for every pair\) or S\*A\*K = 6"):
        build_belief(reg, make_agent_config("psrl:reward_prior=1;2"), task)
    with pytest.raises(ConfigError, match=r"beta-bernoulli: .* has categorical rewards with 3 levels per pair"):
        build_belief(reg, make_agent_config("psrl:rewards=beta-bernoulli"), task)
    # The categorical belief also takes Bernoulli tasks (levels 0 and the scale).
    b = build_belief(reg, make_agent_config("psrl:rewards=categorical"), make_problem("bandit").task())
    np.testing.assert_array_equal(b.rewards.levels, [[[0, 1], [0, 1]]])
    # A file's reward_prior table is the default.
    data = {"num_actions": [2], "transitions": [[[1.0], [1.0]]], "reward_levels": list(LEVELS),
            "reward_probs": [[[0, 1, 0], [0.5, 0, 0.5]]], "reward_prior": [[[1, 1, 1], [2, 2, 2]]],
            "episode_length": 1, "episodes": 10}
    path = tmp_path / "cat.json"
    path.write_text(json.dumps(data))
    b = build_belief(reg, make_agent_config("psrl"), make_problem(f"file:path={path}").task())
    np.testing.assert_array_equal(b.rewards.counts[0], [[1, 1, 1], [2, 2, 2]])


@pytest.mark.parametrize("change, match", [
    ({"reward_probs": [[[0, 1], [0.5, 0.5]]]}, r"reward_probs\[0\]\[0\] must list K = 3 values, one per reward level"),
    ({"reward_means": [[0.5, 0.5]]}, r"reward_means is for Bernoulli rewards"),
    ({"reward_prior_alpha": [[1, 1]]}, r"reward_prior_alpha is for Bernoulli rewards"),
    ({"reward_prior": [[[1, 1, 0], [1, 1, 1]]]}, r"reward_prior must be .*each entry > 0.0"),
    ({"reward_levels": [1, 1, 2]}, r"reward_levels\[0\]\[0\] must be distinct"),
    ({"reward_levels": None}, r"categorical rewards need both reward_levels and reward_probs"),
])
def test_bad_categorical_files(tmp_path, capsys, change, match):
    data = {"num_actions": [2], "transitions": [[[1.0], [1.0]]], "reward_levels": list(LEVELS),
            "reward_probs": [[[0, 1, 0], [0.5, 0, 0.5]]], "episode_length": 1, "episodes": 10}
    for k, v in change.items():
        if v is None:
            data.pop(k)
        else:
            data[k] = v
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=match):
        make_problem(f"file:path={path}")
    assert main(["run", "--env", f"file:path={path}", "--agent", "random"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


# --- agents --------------------------------------------------------------------------------------
def test_first_n_learns_mean_rewards_of_categorical_pairs():
    # Arm 0 pays a sure 0.2, arm 1 0 or 1 with probability 0.7 (mean 0.7): after 3 queries per
    # arm First-N exploits arm 1 in nearly every run (P(three draws of arm 1 average <= 0.2) =
    # 0.3^3 = 0.027); its Q-values are mean rewards.
    spec = "categorical-bandit:levels=0;0.2;1,probs=0;1;0;0.3;0;0.7,trials=100"
    res = [run(make_problem(spec), make_agent_config("first-n:n=3"), seed=s) for s in range(10)]
    assert all(r.queries == 6 for r in res)
    assert np.mean([(r.actions == 1).mean() for r in res]) > 0.8


def test_learner_statistics_with_negative_levels():
    spec = "categorical-bandit:levels=-5;-1,probs=0;1;1;0,trials=6"
    agent = make_agent_config("q-learner:query=always,epsilon=0,reward_estimate=posterior,reward_prior=1")
    res = run(make_problem(spec), agent, seed=0)
    assert res.queries == 6
    from arlkit.modelfree.learner import QLearner

    learner = QLearner(make_problem(spec).task(), reward_estimate="posterior", reward_prior=1.0)
    learner.observe(0, 1, -5.0, 0, True)
    # reward_max is the largest observed reward, -5 (not the 0 it starts at).
    assert learner.reward_max[0][1] == -5.0 and learner.reward_max[0][0] == 0.0
    # Symmetric Dirichlet(1) over the levels (-5, -1): (-5 + 1 * (-6)) / (1 + 2).
    assert learner.reward_estimate(0, 1) == pytest.approx(-11 / 3)
    assert learner.reward_estimate(0, 0) == pytest.approx(-3.0)  # the prior mean


def test_psrl_and_optimism_plan_with_expected_rewards():
    spec = "categorical-bandit:levels=0;0.2;1,probs=0;1;0;0.3;0;0.7,trials=50"
    for agent in ("psrl", "optimistic", "mcch"):
        res = run(make_problem(spec), make_agent_config(agent), seed=1)
        assert res.steps == 50 and np.isfinite(res.total_return)
    # Known rewards: the known-rewards belief plans with the true expected rewards (arm 1).
    p = attrs.evolve(make_problem(spec), rewards_known=True)
    res = run(p, make_agent_config("psrl"), seed=0)
    assert (res.actions == 1).all() and res.extra["reward_posterior_mean"] == [[pytest.approx(0.2),
                                                                                pytest.approx(0.7)]]


def test_value_iteration_against_enumeration_on_a_categorical_chain():
    # Brute force over the 2 deterministic policies of state 0 (state 1 has one action).
    p = chain_problem(horizon=2)
    q = finite_horizon_q(p)
    assert q[0, 0].tolist() == pytest.approx([-1.0 + 4.4, 5.0 + 4.4])


def test_random_mdp_with_levels():
    a = make_problem("random-mdp:seed=4,levels=-1;0;2")
    b = make_problem("random-mdp:seed=4")
    np.testing.assert_array_equal(a.transitions, b.transitions)  # drawn first, the same
    assert a.categorical and a.reward_probs.shape == (5, 3, 3)
    np.testing.assert_allclose(a.reward_probs.sum(-1), 1.0)
    assert a.task().reward_prior.shape == (5, 3, 3)
