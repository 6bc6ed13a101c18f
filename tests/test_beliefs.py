"""Belief models: exact conjugate updates (against closed forms), the null reward, episode ends
and full-model sampling."""

import attrs
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arlkit import ARLProblem, ConfigError, SpecError, get_registry, make_problem
from arlkit.agents.base import BeliefAgentConfig, build_belief
from arlkit.belief import Belief, RewardBelief, TransitionBelief
from arlkit.registry import component


def task_of(S=3, A=2, **kw):
    trans = np.full((S, A, S), 1.0 / S)
    return ARLProblem(num_actions=[A] * S, transitions=trans, reward_means=np.full((S, A), 0.5),
                      reward_scale=np.full((S, A), 0.25), horizon=10, **kw).task()


# A step: (s, a, observed reward: None / 0 / success, s', episode_end)
steps_strategy = st.lists(
    st.tuples(st.integers(0, 2), st.integers(0, 1), st.sampled_from([None, 0.0, 0.25]), st.integers(0, 2),
              st.booleans()),
    max_size=60)


@settings(max_examples=150, deadline=None)
@given(steps_strategy, st.floats(0.05, 5.0), st.floats(0.05, 5.0), st.floats(0.05, 3.0))
def test_posterior_equals_closed_form(steps, a0, b0, d0):
    task = task_of()
    belief = Belief(RewardBelief.beta_bernoulli(task, a0, b0), TransitionBelief.dirichlet(task, d0))
    for s, a, r, s2, end in steps:
        belief.update(s, a, r, s2, end)
    succ = np.zeros((3, 2))
    fail = np.zeros((3, 2))
    n = np.zeros((3, 2, 3))
    for s, a, r, s2, end in steps:
        if r is not None:  # the null reward carries no information about the reward
            (succ if r > 0 else fail)[s, a] += 1
        if not end:  # at an episode's end the reset replaces the transition
            n[s, a, s2] += 1
    np.testing.assert_allclose(belief.rewards.alpha, a0 + succ, rtol=1e-14)
    np.testing.assert_allclose(belief.rewards.beta, b0 + fail, rtol=1e-14)
    np.testing.assert_allclose(belief.rewards.mean(), (a0 + succ) / (a0 + b0 + succ + fail))
    np.testing.assert_allclose(belief.transitions.counts, d0 + n, rtol=1e-14)
    np.testing.assert_allclose(belief.transitions.mean(), (d0 + n) / (3 * d0 + n.sum(-1, keepdims=True)))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 2), st.integers(0, 1), st.integers(0, 2)), max_size=40),
       st.integers(0, 10_000))
def test_per_row_dirichlet_prior(obs, seed):
    task = task_of()
    prior = np.random.default_rng(seed).uniform(0.1, 3.0, size=(3, 2, 3))
    tb = TransitionBelief.dirichlet(task, prior)
    for s, a, s2 in obs:
        tb.update(s, a, s2)
    n = np.zeros((3, 2, 3))
    for s, a, s2 in obs:
        n[s, a, s2] += 1
    np.testing.assert_allclose(tb.counts, prior + n)
    np.testing.assert_allclose(tb.mean(), (prior + n) / (prior + n).sum(-1, keepdims=True))
    prior[0, 0, 0] = 0.0
    with pytest.raises(ConfigError, match="transition_alpha must be > 0"):
        TransitionBelief.dirichlet(task, prior)


def test_null_reward_never_updates():
    task = task_of()
    b = Belief(RewardBelief.beta_bernoulli(task), TransitionBelief.dirichlet(task))
    before = b.copy()
    for _ in range(20):
        b.update(1, 1, None, 2, False)
    np.testing.assert_array_equal(b.rewards.alpha, before.rewards.alpha)
    np.testing.assert_array_equal(b.rewards.beta, before.rewards.beta)
    assert b.transitions.counts[1, 1, 2] == before.transitions.counts[1, 1, 2] + 20  # s' is still seen


def test_transition_update_skipped_at_episode_end_but_reward_kept():
    task = task_of()
    b = Belief(RewardBelief.beta_bernoulli(task), TransitionBelief.dirichlet(task))
    b.update(0, 1, 0.25, 2, True)
    np.testing.assert_array_equal(b.transitions.counts, 0.5)
    assert b.rewards.alpha[0, 1] == 1.5 and b.rewards.beta[0, 1] == 0.5


def test_copy_is_independent():
    task = task_of()
    b = Belief(RewardBelief.beta_bernoulli(task), TransitionBelief.dirichlet(task))
    c = b.copy()
    c.update(0, 0, 0.0, 1, False)
    assert b.rewards.beta[0, 0] == 0.5 and b.transitions.counts[0, 0, 1] == 0.5


def test_known_parts_never_update():
    prob = make_problem("double-loop:l=2")
    task = prob.task()
    kr = RewardBelief.known_rewards(task)
    kt = TransitionBelief.known_transitions(make_problem("late-fork:n=2").task())
    before = kr.copy()
    kr.update(2, 0, 1.0)
    np.testing.assert_array_equal(kr.alpha, before.alpha)
    np.testing.assert_array_equal(kr.mean(), prob.reward_means)
    kt.update(0, 0, 2)
    np.testing.assert_array_equal(kt.mean(), make_problem("late-fork:n=2").transitions)
    with pytest.raises(ConfigError, match="does not reveal its rewards"):
        RewardBelief.known_rewards(make_problem("bandit").task())
    with pytest.raises(ConfigError, match="does not reveal its transitions"):
        TransitionBelief.known_transitions(prob.task())


def test_zero_scale_rewards_are_uninformative():
    # A pair whose reward is always 0 (scale 0) says nothing about its Bernoulli mean.
    task = ARLProblem(num_actions=[2], transitions=np.ones((1, 2, 1)), reward_means=[[0.5, 0.5]],
                      reward_scale=[[0.0, 1.0]]).task()
    rb = RewardBelief.beta_bernoulli(task)
    rb.update(0, 0, 0.0)
    rb.update(0, 1, 0.0)
    assert rb.beta.tolist() == [[0.5, 1.5]]


# --- sampling a full model -----------------------------------------------------------------------
def test_sample_model_moments_and_known_parts():
    task = task_of()
    b = Belief(RewardBelief.beta_bernoulli(task, 2.0, 3.0), TransitionBelief.dirichlet(task, [1.0, 2.0, 5.0]))
    b.rewards.known[1, 0] = True
    b.rewards.known_mean[1, 0] = 0.123
    b.transitions.known[2, 1] = True
    b.transitions.known_probs[2, 1] = [0.0, 1.0, 0.0]
    rng = np.random.default_rng(5)
    n = 4000
    draws = [b.sample_model(rng) for _ in range(n)]
    means = np.array([d[0] for d in draws])
    rows = np.array([d[1] for d in draws])
    assert (means[:, 1, 0] == 0.123).all()
    assert (rows[:, 2, 1] == [0.0, 1.0, 0.0]).all()
    np.testing.assert_allclose(rows.sum(-1), 1.0)
    # Beta(2, 3): mean 0.4, variance 0.04; 5 standard errors of n draws.
    assert abs(means[:, 0, 0].mean() - 0.4) < 5 * np.sqrt(0.04 / n)
    # Dirichlet(1, 2, 5): entry 2 has mean 5/8, variance m(1-m)/(8+1).
    m = 5 / 8
    assert abs(rows[:, 0, 0, 2].mean() - m) < 5 * np.sqrt(m * (1 - m) / 9 / n)


def test_sample_model_underflowing_row_is_a_distribution():
    # Tiny pseudo-counts: every gamma draw underflows to 0; the row must still sum to 1
    # (all mass on the largest count).
    task = task_of()
    tb = TransitionBelief.dirichlet(task, np.broadcast_to([1e-12, 3e-12, 2e-12], (3, 2, 3)))
    b = Belief(RewardBelief.beta_bernoulli(task), tb)
    _, probs = b.sample_model(np.random.default_rng(0))
    np.testing.assert_array_equal(probs, np.broadcast_to([0.0, 1.0, 0.0], (3, 2, 3)))


# --- belief parts chosen in an agent spec -----------------------------------------------------------
@component("agent", "belief-probe")
@attrs.frozen
class BeliefProbe(BeliefAgentConfig):
    """A test-only agent config that keeps a belief."""

    parts: dict | None = None


def probe(spec_values: dict, env: str) -> Belief:
    from arlkit.compose import parse_with_parts

    reg = get_registry()
    conf = parse_with_parts(BeliefProbe, spec_values, reg, owner="belief-probe")
    return build_belief(reg, conf, make_problem(env).task())


def test_auto_beliefs_follow_what_the_environment_reveals():
    b = probe({}, "bandit")  # rewards unknown, transitions known
    assert not b.rewards.known.any() and b.transitions.known.all()
    np.testing.assert_array_equal(b.rewards.alpha, 0.5)
    b = probe({}, "double-loop:l=3")  # regular RL: rewards known, Dirichlet(1/S) transitions
    assert b.rewards.known.all() and not b.transitions.known.any()
    np.testing.assert_allclose(b.transitions.counts, 1.0 / 7)
    b = probe({}, "late-fork:n=2,transitions=unknown")
    np.testing.assert_allclose(b.transitions.counts, 0.5)


def test_belief_parameters_in_agent_specs():
    b = probe({"reward_alpha": "1", "reward_beta": "2", "transition_alpha": "0.3"},
              "random-mdp:seed=1")
    np.testing.assert_array_equal(b.rewards.alpha, 1.0)
    np.testing.assert_array_equal(b.rewards.beta, 2.0)
    np.testing.assert_allclose(b.transitions.counts, 0.3)
    b = probe({"transitions": "dirichlet"}, "late-fork:n=2")  # known, but the agent may learn them
    assert not b.transitions.known.any()


def test_belief_part_errors():
    with pytest.raises(SpecError, match="is a transition belief"):
        probe({"rewards": "dirichlet"}, "bandit")
    with pytest.raises(SpecError, match="is a reward belief"):
        probe({"transitions": "beta-bernoulli"}, "bandit")
    with pytest.raises(ConfigError, match="does not reveal its rewards"):
        probe({"rewards": "known-rewards"}, "bandit")
    with pytest.raises(SpecError, match=r"unknown belief 'gaussian'; known beliefs: .*beta-bernoulli"):
        probe({"rewards": "gaussian"}, "bandit")
    with pytest.raises(SpecError, match=r"beta-bernoulli: reward_alpha must be a list of numbers \(separated by ';'\), each entry > 0.0 and "
                                        r"<= 1000000.0 \(or auto\), got -1.0$"):
        probe({"reward_alpha": "-1"}, "bandit")
    with pytest.raises(SpecError, match=r"unknown key 'alpha'; accepted keys: .*rewards=auto.*reward_alpha=auto"):
        probe({"alpha": "1"}, "bandit")


def test_a_key_for_a_part_that_is_not_chosen_is_an_error_not_ignored():
    # transitions=known-transitions takes no transition_alpha; the auto rewards slot must not
    # swallow it (it is not a reward-belief key either).
    with pytest.raises(SpecError) as info:
        probe({"transitions": "known-transitions", "transition_alpha": "0.3"}, "late-fork:n=2")
    assert str(info.value) == ("belief-probe: unknown key 'transition_alpha' (it is a key of transitions=dirichlet, "
                               "and belief-probe's transitions is known-transitions: add transitions=dirichlet); "
                               "accepted keys: rewards=auto, "
                               "reward_alpha=auto, reward_beta=auto, reward_prior=auto, transitions=known-transitions")
    with pytest.raises(SpecError, match=r"unknown key 'reward_alpha' \(it is a key of rewards=beta-bernoulli, and "
                                        r"belief-probe's rewards is known-rewards: add rewards=beta-bernoulli\); "
                                        r"accepted keys: rewards=known-rewards, "
                                        r"transitions=auto, transition_alpha=auto$"):
        probe({"rewards": "known-rewards", "reward_alpha": "3"}, "double-loop")
