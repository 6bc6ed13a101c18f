"""The ARL problem model: validation (each error names its field) and the step function."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arlkit import ARLProblem, ConfigError


def chain(S=3, **kw):
    """A deterministic chain 0 -> 1 -> ... -> S-1 -> 0 with one action per state."""
    trans = np.zeros((S, 1, S))
    for s in range(S):
        trans[s, 0, (s + 1) % S] = 1.0
    base = dict(num_actions=[1] * S, transitions=trans, reward_means=np.full((S, 1), 0.5))
    base.update(kw)
    return ARLProblem(**base)


def raises(match, **kw):
    return pytest.raises(ConfigError, match=match)


# --- validation: each bad value raises a ConfigError naming the field -------------------------
@pytest.mark.parametrize("field, value, match", [
    ("query_cost", -0.1, r"query_cost must be a number, >= 0.0 and <= 1000000.0, got -0.1"),
    ("query_cost", float("nan"), r"query_cost"),
    ("query_cost", "x", r"query_cost"),
    ("query_cost", 1e7, r"query_cost must be a number, >= 0.0 and <= 1000000.0, got 10000000.0"),
    ("query_cost", 10**400, r"query_cost must be a number.*got 1000000000"),
    ("horizon", 0, r"horizon must be an integer, >= 1 and <= 10000000, got 0"),
    ("horizon", -5, r"horizon"),
    ("horizon", 2.5, r"horizon"),
    ("horizon", True, r"horizon"),
    ("horizon", 10_000_001, r"horizon must be an integer, >= 1 and <= 10000000, got 10000001"),
    ("episode_length", 0, r"episode_length must be an integer, >= 1"),
    ("episode_length", True, r"episode_length"),
    ("episode_length", 1.5, r"episode_length"),
    ("discount", 0.0, r"discount must be a number, > 0.0 and <= 1.0"),
    ("discount", 1.5, r"discount"),
    ("discount", "x", r"discount"),
    ("suggested_transition_alpha", 1e9, r"suggested_transition_alpha must be a number, > 0.0 and <= 1000000.0"),
    ("regular_rl", 1, r"regular_rl must be true or false, got 1"),
    ("name", 5, r"name must be a string, got 5"),
    ("start_state", 3, r"start_state must be an integer in 0\.\.2"),
    ("start_state", -1, r"start_state"),
    ("start_state", True, r"start_state"),
])
def test_bad_scalar_field_is_named(field, value, match):
    with pytest.raises(ConfigError, match=match):
        chain(**{field: value})


def test_reward_means_outside_unit_interval():
    for bad in (1.2, -0.1, float("nan")):
        with pytest.raises(ConfigError, match=r"reward_means must be probabilities in \[0, 1\]"):
            chain(reward_means=[[0.5], [bad], [0.5]])


def test_transition_probability_outside_unit_interval():
    with pytest.raises(ConfigError, match=r"transitions must be probabilities in \[0, 1\]"):
        ARLProblem(num_actions=[1, 1], transitions=[[[1.5, -0.5]], [[1, 0]]], reward_means=[[0], [0]])


def test_transition_row_not_summing_to_one_names_the_row():
    with pytest.raises(ConfigError, match=r"transitions: each row .* must sum to 1; rows \(s, a\) = \[\(1, 0\)\]"):
        ARLProblem(num_actions=[1, 1], transitions=[[[0.5, 0.5]], [[0.3, 0.3]]], reward_means=[[0], [0]])


def test_reward_scale_outside_its_bounds():
    for bad in (-1.0, float("inf"), 1e7):
        with pytest.raises(ConfigError, match=r"reward_scale must be finite, >= 0 and <= 1,000,000"):
            chain(reward_scale=[[1.0], [bad], [1.0]])


def test_the_transition_table_is_bounded_before_it_is_copied():
    # num_actions asks for a [2, 10^8, 2] table; the error names the estimate, not a MemoryError.
    with pytest.raises(ConfigError, match=r"the transition table \[S, A, S\] = \[2, 100,000,000, 2\] would take "
                                          r"3.2 GB, more than the 128 MiB arlkit allows per array"):
        ARLProblem(num_actions=[1, 10**8], transitions=[[[1.0]]], reward_means=[[0.0]])


@pytest.mark.parametrize("num_actions, match", [
    ([], r"num_actions must be a non-empty list"),
    ([1, 0, 1], r"num_actions must be >= 1 in every state"),
    ([1, 1.5, 1], r"num_actions must be a list of integers"),
    ([1, True, 1], r"num_actions must be a list of integers"),
    ([[1], [1, 2]], r"num_actions"),
])
def test_bad_num_actions(num_actions, match):
    with pytest.raises(ConfigError, match=match):
        ARLProblem(num_actions=num_actions, transitions=np.ones((3, 1, 3)) / 3, reward_means=np.zeros((3, 1)))


@pytest.mark.parametrize("field, value, match", [
    ("transitions", np.ones((3, 1, 2)) / 2, r"transitions must have shape \[S, A, S\] = \[3, 1, 3\]"),
    ("reward_means", np.zeros((3, 2)), r"reward_means must have shape \[S, A\] = \[3, 1\]"),
    ("reward_scale", np.ones((2, 1)), r"reward_scale must have shape \[3, 1\]"),
    ("transitions", [[[1, 0, 0]], [[0, 1]]], r"transitions must be a rectangular array"),
    ("reward_means", [[0.5], ["a"], [0.5]], r"reward_means must be a rectangular array"),
])
def test_bad_shapes_name_the_field(field, value, match):
    with pytest.raises(ConfigError, match=match):
        chain(**{field: value})


def test_unavailable_entries_are_ignored_and_made_inert():
    # State 1 has one action of two: its second row and mean are garbage and must be ignored.
    trans = np.array([[[0, 1], [1, 0]], [[1, 0], [7, -3]]], dtype=float)
    means = np.array([[0.2, 0.7], [0.4, 99.0]])
    p = ARLProblem(num_actions=[2, 1], transitions=trans, reward_means=means)
    assert p.available_mask().tolist() == [[True, True], [True, False]]
    assert p.transitions[1, 1].tolist() == [1.0, 0.0]
    assert p.reward_means[1, 1] == 0.0
    assert p.reward_means[0].tolist() == [0.2, 0.7]


def test_max_episode_return_ignores_unavailable_actions():
    # State 0's second action does not exist; its scale (10) must not enter the bound.
    p = ARLProblem(num_actions=[1, 2], transitions=np.full((2, 2, 2), 0.5), reward_means=np.full((2, 2), 0.5),
                   reward_scale=[[1.0, 10.0], [2.0, 0.5]], episode_length=3, horizon=6)
    assert p.task().max_episode_return() == 3 * 2.0


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 5), st.integers(1, 3), st.integers(0, 10_000), st.floats(0.0, 5.0))
def test_any_valid_random_problem_is_accepted(S, A, seed, c):
    rng = np.random.default_rng(seed)
    rows = rng.dirichlet(np.ones(S), size=(S, A))
    num_actions = rng.integers(1, A + 1, size=S)
    num_actions[rng.integers(S)] = A  # A is the largest number of actions
    p = ARLProblem(num_actions=num_actions, transitions=rows,
                   reward_means=rng.random((S, A)), query_cost=c, horizon=4)
    assert p.num_states == S and p.query_cost == c


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 5), st.floats(1e-3, 0.5), st.integers(0, 10_000))
def test_any_row_off_by_more_than_tolerance_is_rejected(S, eps, seed):
    rng = np.random.default_rng(seed)
    rows = rng.dirichlet(np.ones(S), size=(S, 1))
    rows[rng.integers(S), 0] *= 1 - eps  # sums to 1 - eps
    with pytest.raises(ConfigError, match="sum to 1"):
        ARLProblem(num_actions=[1] * S, transitions=rows, reward_means=np.zeros((S, 1)))


# --- with_horizon ----------------------------------------------------------------------------
def test_with_horizon():
    p = chain(episode_length=3, horizon=3)
    assert p.with_horizon(episodes=4).horizon == 12
    assert p.with_horizon(episodes=3_333_333).horizon == 9_999_999  # at the bound: allowed
    assert p.with_horizon(steps=7).horizon == 7
    assert p.with_horizon(query_cost=2.0).query_cost == 2.0
    for kw, match in [(dict(episodes=0), "episodes must be an integer >= 1"),
                      (dict(steps=-1), "steps must be an integer >= 1"),
                      (dict(query_cost=-1.0), "cost must be a number >= 0"),
                      (dict(query_cost=2e6), r"cost must be a number >= 0 and <= 1,000,000 .*MAX_MAGNITUDE"),
                      (dict(episodes=2, steps=3), "either episodes or steps"),
                      (dict(episodes=3_333_334), r"3,333,334 episodes of 3 steps makes 10,000,002 steps, more "
                                                 r"than the 10,000,000 a run may take \(arlkit.limits.MAX_STEPS"),
                      (dict(episodes=10**400), r"about 10\^400 episodes of 3 steps makes about 10\^400 steps"),
                      (dict(steps=10**7 + 1), r"10,000,001 steps are more than the 10,000,000")]:
        with pytest.raises(ConfigError, match=match):
            p.with_horizon(**kw)
    with pytest.raises(ConfigError, match="continuing task: give steps"):
        chain(episode_length=None, horizon=10).with_horizon(episodes=2)


# --- the step function ---------------------------------------------------------------------
def test_step_rejects_unavailable_action():
    p = chain()
    rng = np.random.default_rng(0)
    for a in (1, -1):
        with pytest.raises(ConfigError, match=rf"action {a} is not available in state 0 \(allowed 0\.\.0\)"):
            p.step(0, 0, False, a, rng)


def test_null_reward_without_query_and_observed_with_one():
    p = chain(reward_means=[[1.0], [1.0], [1.0]], reward_scale=[[0.25], [0.25], [0.25]])
    rng = np.random.default_rng(0)
    out = p.step(0, 0, False, 0, rng)
    assert out.reward == 0.25 and out.observed_reward is None  # earned, not seen
    out = p.step(0, 0, True, 0, rng)
    assert out.reward == 0.25 and out.observed_reward == 0.25


def test_regular_rl_always_observes():
    p = chain(regular_rl=True)
    out = p.step(0, 0, False, 0, np.random.default_rng(1))
    assert out.observed_reward == out.reward
    assert p.task().query_cost == 0.0 and p.task().regular_rl


def test_episode_end_resets_to_start_state():
    p = chain(S=4, episode_length=2, horizon=8, start_state=1)
    rng = np.random.default_rng(0)
    out = p.step(0, 1, False, 0, rng)
    assert (out.next_state, out.episode_end) == (2, False)
    out = p.step(1, 2, False, 0, rng)
    assert (out.next_state, out.episode_end) == (1, True)  # the reset replaces 2 -> 3
    assert [p.task().episode_end_at(t) for t in range(8)] == [False, True] * 4


@settings(max_examples=25, deadline=None)
@given(st.floats(0.05, 0.95), st.integers(0, 2**31))
def test_step_rewards_and_transitions_have_the_right_frequencies(mean, seed):
    # One state, 2 next states with P = (0.3, 0.7) from a 2-state problem; reward mean `mean`.
    p = ARLProblem(num_actions=[1, 1], transitions=[[[0.3, 0.7]], [[1, 0]]], reward_means=[[mean], [0]],
                   reward_scale=[[2.0], [1.0]], horizon=10)
    rng = np.random.default_rng(seed)
    n = 4000
    outs = [p.step(0, 0, False, 0, rng) for _ in range(n)]
    rewards = np.array([o.reward for o in outs])
    nxt = np.array([o.next_state for o in outs])
    assert set(np.unique(rewards)) <= {0.0, 2.0}
    # 5 standard deviations of a binomial proportion with n = 4000 (sd <= 0.0079).
    assert abs((rewards == 2.0).mean() - mean) < 5 * np.sqrt(mean * (1 - mean) / n)
    assert abs((nxt == 1).mean() - 0.7) < 5 * np.sqrt(0.21 / n)


def test_task_hides_unknown_parts():
    p = chain(transitions_known=False, rewards_known=False)
    t = p.task()
    assert t.known_transitions is None and t.known_reward_means is None
    t = chain(transitions_known=True, rewards_known=True).task()
    np.testing.assert_array_equal(t.known_transitions, p.transitions)
    np.testing.assert_array_equal(t.known_reward_means, p.reward_means)


def test_taskspec_episode_bookkeeping():
    t = chain(episode_length=3, horizon=7).task()
    assert t.num_episodes == 3 and t.steps_per_episode == 3
    assert [t.episode_end_at(i) for i in range(7)] == [False, False, True, False, False, True, True]
    assert chain(episode_length=None, horizon=5).task().num_episodes == 1


def test_step_and_taskspec_agree_on_episode_ends():
    # A horizon that is not a multiple of the episode length truncates the last episode; the
    # run's last step ends it, for the environment and for the agent's TaskSpec alike.
    p = chain(S=4, episode_length=3, horizon=7)
    rng = np.random.default_rng(0)
    state, ends = 0, []
    for t in range(p.horizon):
        out = p.step(t, state, False, 0, rng)
        ends.append(out.episode_end)
        state = out.next_state
    assert ends == [p.task().episode_end_at(t) for t in range(7)]
    assert ends == [False, False, True, False, False, True, True]
