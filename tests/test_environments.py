"""Each environment matches DESIGN.md exactly; problem files load, round-trip and fail clearly."""

import json
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arlkit import ConfigError, SpecError, get_registry, make_agent_config, make_problem, run
from arlkit import environments as envs
from arlkit import problem_file
from arlkit.problem_file import load_problem
from arlkit.value_iteration import finite_horizon_q, optimal_expected_return, random_expected_return

ROOT = Path(__file__).resolve().parents[1]


def deterministic_successor(problem, s, a):
    row = problem.transitions[s, a]
    assert row.max() == 1.0, f"P(.|{s},{a}) is not deterministic: {row}"
    return int(row.argmax())


# --- Bernoulli bandit ---------------------------------------------------------------------------
@pytest.mark.parametrize("p", [(0.2, 0.8), (0.1, 0.5, 0.9), (0.3,)])
def test_bandit(p):
    prob = envs.bandit(p, trials=40)
    assert prob.num_states == 1 and prob.num_actions.tolist() == [len(p)]
    assert prob.steps_per_episode == 1 and prob.horizon == 40
    np.testing.assert_allclose(prob.reward_means[0], p)
    np.testing.assert_array_equal(prob.reward_scale, 1.0)
    assert prob.transitions_known and not prob.rewards_known
    assert optimal_expected_return(prob) == pytest.approx(40 * max(p))
    assert random_expected_return(prob) == pytest.approx(40 * np.mean(p))


def test_bandit_default_is_the_papers_and_prior_is_beta_half():
    prob = make_problem("bandit")
    np.testing.assert_allclose(prob.reward_means[0], (0.2, 0.8))
    conf = get_registry().config("belief", "beta-bernoulli")
    assert (conf.reward_alpha, conf.reward_beta) == (None, None)  # auto: the environment's, else 0.5
    belief = conf.build(prob.task())
    np.testing.assert_array_equal(belief.alpha, 0.5)
    np.testing.assert_array_equal(belief.beta, 0.5)


def test_bandit_spec_with_any_number_of_arms():
    prob = make_problem("bandit:p=0.1;0.2;0.3;0.9,trials=7")
    assert prob.num_actions.tolist() == [4] and prob.horizon == 7
    np.testing.assert_allclose(prob.reward_means[0], (0.1, 0.2, 0.3, 0.9))


# --- Late Fork ----------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 2, 4, 5, 8])
def test_late_fork_structure(n):
    prob = make_problem(f"late-fork:n={n}")
    assert prob.num_states == n + 1  # states 0..N (N=2: 3 states)
    assert prob.steps_per_episode == n + 1 and prob.horizon == 30 * (n + 1)
    assert prob.start_state == 0
    assert prob.num_actions.tolist() == [1] * n + [2]  # one unavoidable action, then the fork
    for s in range(n):
        assert deterministic_successor(prob, s, 0) == s + 1
        assert prob.reward_means[s, 0] == 0.0  # the unavoidable actions pay 0
    assert prob.reward_means[n].tolist() == [0.0, 1.0]
    np.testing.assert_array_equal(prob.reward_scale[prob.available_mask()], 1.0)
    assert prob.max_actions == 2 and prob.transitions_known
    # The fork ends the episode: the episode's last step is at the fork.
    task = prob.task()
    assert task.episode_end_at(n) and not any(task.episode_end_at(t) for t in range(n))


@pytest.mark.parametrize("n, episodes", [(2, 30), (4, 30), (5, 50), (4, 1)])
def test_late_fork_optimum_is_the_number_of_episodes(n, episodes):
    prob = make_problem(f"late-fork:n={n},episodes={episodes}")
    assert optimal_expected_return(prob) == pytest.approx(episodes)
    assert random_expected_return(prob) == pytest.approx(episodes / 2)
    res = run(prob, make_agent_config("optimal"), seed=3)
    assert res.total_return == episodes and res.queries == 0
    # The visited states run 0, 1, ..., N in every episode.
    np.testing.assert_array_equal(res.states, np.tile(np.arange(n + 1), episodes))


def test_late_fork_unknown_transitions():
    prob = make_problem("late-fork:n=3,transitions=unknown")
    assert not prob.transitions_known and prob.task().known_transitions is None
    assert prob.suggested_transition_alpha == 0.5  # the paper's Dirichlet(0.5) rows


# --- Early Fork ---------------------------------------------------------------------------------
def _chains(prob, n):
    """The states of chain A and chain B, followed from the fork through the transitions."""
    chains = []
    for action in (0, 1):
        s, visited = deterministic_successor(prob, 0, action), []
        for _ in range(n - 1):
            visited.append(s)
            s = deterministic_successor(prob, s, 0)
        assert s == 0 and len(set(visited)) == n - 1 and 0 not in visited  # back to the fork (the reset)
        chains.append(visited)
    return chains


@pytest.mark.parametrize("n", [2, 4, 5, 7])
@pytest.mark.parametrize("rewards", ["paper", "scaled"])
def test_early_fork_structure(n, rewards):
    prob = make_problem(f"early-fork:n={n},rewards={rewards}")
    assert prob.num_states == 2 * n - 1  # N=5: 9 states
    assert prob.steps_per_episode == n and prob.horizon == 30 * n
    assert prob.num_actions.tolist() == [2] + [1] * (2 * n - 2)
    assert prob.transitions_known
    chain_a, chain_b = _chains(prob, n)
    assert chain_a == list(range(1, n)) and chain_b == list(range(n, 2 * n - 1))
    # The chains end the episode after N steps.
    task = prob.task()
    assert [task.episode_end_at(t) for t in range(n)] == [False] * (n - 1) + [True]


@pytest.mark.parametrize("n", [2, 4, 5, 7])
def test_early_fork_paper_rewards_pay_one_at_the_end_of_chain_a(n):
    """The paper's reading: Bernoulli rewards on the levels {0, 1} (scale 1 everywhere); only
    chain A's last step pays (mean 1), so an episode pays at most 1 and only on chain A."""
    prob = make_problem(f"early-fork:n={n}")
    avail = prob.available_mask()
    np.testing.assert_array_equal(prob.reward_scale[avail], 1.0)
    np.testing.assert_array_equal(prob.task().reward_levels[avail], [[0.0, 1.0]] * int(avail.sum()))
    chain_a, chain_b = _chains(prob, n)
    want = np.zeros_like(prob.reward_means)
    want[chain_a[-1], 0] = 1.0
    np.testing.assert_array_equal(prob.reward_means, want)
    # chain_b sets chain B's last step's chance of 1 (the other reading), nothing else.
    half = make_problem(f"early-fork:n={n},chain_b=0.5")
    want[chain_b[-1], 0] = 0.5
    np.testing.assert_array_equal(half.reward_means, want)


@pytest.mark.parametrize("n", [2, 4, 5])
def test_early_fork_pays_moves_the_paying_step_and_nothing_else(n):
    """``pays=first`` / ``pays=fork`` put each chain's one paying step at its first state / on
    the fork action into it; transitions, scales and the agent's prior are the last-step build's."""
    last = make_problem(f"early-fork:n={n},chain_b=0.5")
    chain_a, chain_b = _chains(last, n)
    for pays, (a_at, b_at) in {"first": ((chain_a[0], 0), (chain_b[0], 0)), "fork": ((0, 0), (0, 1))}.items():
        prob = make_problem(f"early-fork:n={n},chain_b=0.5,pays={pays}")
        want = np.zeros_like(last.reward_means)
        want[a_at] = 1.0
        want[b_at] = 0.5
        np.testing.assert_array_equal(prob.reward_means, want)
        np.testing.assert_array_equal(prob.transitions, last.transitions)
        np.testing.assert_array_equal(prob.reward_scale, last.reward_scale)
        for field in ("reward_prior", "reward_levels", "known_transitions", "num_actions"):
            np.testing.assert_array_equal(np.asarray(getattr(prob.task(), field), dtype=float),
                                          np.asarray(getattr(last.task(), field), dtype=float))
        assert optimal_expected_return(prob) == pytest.approx(optimal_expected_return(last))
    assert make_problem(f"early-fork:n={n},pays=last").name == make_problem(f"early-fork:n={n}").name


@pytest.mark.parametrize("n, episodes", [(4, 30), (5, 30), (4, 50), (5, 50), (3, 2)])
def test_early_fork_paper_optimum_is_one_an_episode(n, episodes):
    prob = make_problem(f"early-fork:n={n},episodes={episodes}")
    assert optimal_expected_return(prob) == pytest.approx(episodes)  # chain A, 1 an episode
    assert random_expected_return(prob) == pytest.approx(episodes / 2)  # a coin flip at the fork
    Q = finite_horizon_q(prob)
    assert Q[0, 0, 0] - Q[0, 0, 1] == pytest.approx(1.0)  # chain A against chain B, one episode
    half = make_problem(f"early-fork:n={n},episodes={episodes},chain_b=0.5")
    assert optimal_expected_return(half) == pytest.approx(episodes)
    assert random_expected_return(half) == pytest.approx(episodes * 0.75)


@pytest.mark.parametrize("n", [2, 4, 5, 7])
def test_early_fork_scaled_is_the_first_build(n):
    """rewards=scaled is arlkit's first Early Fork, unchanged (the records made before the
    rebuild used it): both fork actions mean 1.0, chain A 1.0 and chain B 0.5 at every step,
    every reward scaled by 1/N."""
    prob = make_problem(f"early-fork:n={n},rewards=scaled")
    avail = prob.available_mask()
    np.testing.assert_allclose(prob.reward_scale[avail], 1.0 / n)
    assert prob.reward_means[0].tolist() == [1.0, 1.0]  # both fork actions pay 1.0
    chain_a, chain_b = _chains(prob, n)
    assert [prob.reward_means[s, 0] for s in chain_a] == [1.0] * (n - 1)
    assert [prob.reward_means[s, 0] for s in chain_b] == [0.5] * (n - 1)
    assert prob.name == f"early-fork:n={n},rewards=scaled"


@pytest.mark.parametrize("n, episodes", [(4, 30), (5, 30), (5, 50), (3, 2)])
def test_early_fork_scaled_optimum(n, episodes):
    prob = make_problem(f"early-fork:n={n},episodes={episodes},rewards=scaled")
    # Chain A pays N * (1/N) = 1 per episode: the most an episode can pay.
    assert optimal_expected_return(prob) == pytest.approx(episodes)
    assert prob.task().max_episode_return() == pytest.approx(1.0)
    chain_b = 1.0 / n + (n - 1) * 0.5 / n
    assert random_expected_return(prob) == pytest.approx(episodes * (1.0 + chain_b) / 2)
    Q = finite_horizon_q(prob)
    assert Q[0, 0, 0] - Q[0, 0, 1] == pytest.approx((n - 1) * 0.5 / n)


@pytest.mark.parametrize("spec, message", [
    ("early-fork:rewards=bogus", "rewards must be one of paper, scaled"),
    ("early-fork:chain_b=1.5", "chain_b"),
    ("early-fork:rewards=scaled,chain_b=0.5", "chain_b applies to rewards=paper only"),
])
def test_early_fork_bad_keys_are_one_clear_error(spec, message):
    with pytest.raises((ConfigError, SpecError)) as err:
        make_problem(spec)
    assert message in str(err.value) and "\n" not in str(err.value)


# --- Double-Loop --------------------------------------------------------------------------------
@pytest.mark.parametrize("L", [2, 4, 7, 10])
def test_double_loop_structure(L):
    prob = make_problem(f"double-loop:l={L}")
    S = 2 * L + 1
    assert prob.num_states == S and prob.num_actions.tolist() == [2] * S
    assert prob.episode_length is None and prob.horizon == 1000 and prob.discount == 0.95
    assert prob.regular_rl and prob.rewards_known and not prob.transitions_known
    assert prob.suggested_transition_alpha == pytest.approx(1.0 / S)
    assert prob.start_state == 0 and prob.query_cost == 0.0 and prob.task().query_cost == 0.0
    assert np.isin(prob.transitions, (0.0, 1.0)).all()  # deterministic
    succ = lambda s, a: deterministic_successor(prob, s, a)  # noqa: E731
    assert succ(0, 0) == 1 and succ(0, 1) == L + 1
    expected = lambda s, a: prob.reward_means[s, a] * prob.reward_scale[s, a]  # noqa: E731
    for s in range(1, L + 1):  # loop A: any action moves on; L -> 0 pays 1
        for a in (0, 1):
            assert succ(s, a) == (s + 1 if s < L else 0)
            assert expected(s, a) == (1.0 if s == L else 0.0)
    for s in range(L + 1, 2 * L + 1):  # loop B: action 0 -> 0, action 1 moves on; 2L -> 0 pays 2
        assert succ(s, 0) == 0 and expected(s, 0) == 0.0
        assert succ(s, 1) == (s + 1 if s < 2 * L else 0)
        assert expected(s, 1) == (2.0 if s == 2 * L else 0.0)
    assert expected(0, 0) == expected(0, 1) == 0.0
    # Rewards are deterministic: every mean is 0 or 1.
    assert np.isin(prob.reward_means, (0.0, 1.0)).all()


def test_double_loop_optimum_over_1000_steps_is_400():
    prob = make_problem("double-loop:l=4")
    assert optimal_expected_return(prob) == pytest.approx(400.0)
    res = run(prob, make_agent_config("optimal"), seed=0)
    assert res.total_return == 400.0 and res.queries == 0 and res.steps == 1000


@pytest.mark.parametrize("L", [5, 6, 10])
def test_double_loop_optimum_follows_loop_b(L):
    # Loop B pays 2 every L+1 steps; loop A pays only 1 in the same time.
    prob = make_problem(f"double-loop:l={L}")
    assert optimal_expected_return(prob) == pytest.approx(2 * (1000 // (L + 1)))


# --- random MDP ---------------------------------------------------------------------------------
def test_random_mdp_shape_and_defaults():
    prob = make_problem("random-mdp:seed=3")
    assert prob.num_states == 5 and prob.num_actions.tolist() == [3] * 5
    assert prob.start_state == 0 and prob.episode_length == 100 and prob.horizon == 100
    assert not prob.transitions_known and not prob.rewards_known
    assert prob.suggested_transition_alpha == 0.2
    np.testing.assert_allclose(prob.transitions.sum(-1), 1.0)
    np.testing.assert_array_equal(prob.reward_scale, 1.0)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_random_mdp_is_seeded_and_reproducible(seed):
    a, b = envs.random_mdp(seed), envs.random_mdp(seed)
    np.testing.assert_array_equal(a.transitions, b.transitions)
    np.testing.assert_array_equal(a.reward_means, b.reward_means)
    c = envs.random_mdp(seed + 1)
    assert not np.array_equal(a.reward_means, c.reward_means)


def test_random_mdp_values_are_pinned():
    # Rand-25 must be the same 25 MDPs on every machine and in every version: pin one value.
    first = envs.random_mdp(0)
    np.testing.assert_allclose(first.reward_means[0], [0.9956156768152696, 0.40457516092351536,
                                                       0.008205095480533607], rtol=1e-12)
    np.testing.assert_allclose(first.transitions[0, 0, 2:], [0.9636923095408779, 0.029654699272484958,
                                                            0.006639380614757215], rtol=1e-12)
    again = make_problem("random-mdp:seed=0")
    np.testing.assert_array_equal(first.reward_means, again.reward_means)
    rand25 = [envs.random_mdp(s).reward_means for s in range(25)]
    assert len({m.tobytes() for m in rand25}) == 25


def test_random_mdp_follows_the_generating_prior():
    # 400 MDPs: 6000 reward means ~ Beta(0.5, 0.5) (mean 1/2, variance 1/8) and 6000 rows
    # ~ Dirichlet(0.2 x 5) (each entry mean 1/5, variance 0.2*0.8/(1+1) = 0.08).
    means = np.concatenate([envs.random_mdp(s).reward_means.ravel() for s in range(400)])
    rows = np.concatenate([envs.random_mdp(s).transitions.reshape(-1, 5) for s in range(400)])
    n = means.size
    # Standard errors: sqrt(0.125/n) = 0.0046 for the mean; the variance's is below 0.002.
    assert abs(means.mean() - 0.5) < 5 * np.sqrt(0.125 / n)
    assert abs(means.var() - 0.125) < 0.01
    assert abs(rows[:, 0].mean() - 0.2) < 5 * np.sqrt(0.08 / n)
    assert abs(rows[:, 0].var() - 0.08) < 0.01


# --- baselines through the runner ---------------------------------------------------------------
def test_optimal_minus_queries_pays_for_k_queries():
    prob = make_problem("late-fork:n=4")
    res = run(prob, make_agent_config("optimal-minus-queries:k=3"), seed=0)
    assert res.queries == 3 and res.earned == 30 and res.total_return == 30 - 3 * 0.5
    assert res.queried[:3].all() and not res.queried[3:].any()


def test_random_baseline_is_lower_and_seeded():
    prob = make_problem("late-fork:n=4", episodes=200)
    a = run(prob, make_agent_config("random"), seed=11)
    b = run(prob, make_agent_config("random"), seed=11)
    assert a.total_return == b.total_return and np.array_equal(a.actions, b.actions)
    # Binomial(200, 1/2): mean 100, sd 7.1.
    assert abs(a.total_return - 100) < 5 * 7.1


# --- problem files ------------------------------------------------------------------------------
def problem_to_data(p) -> dict:
    """A problem as file data: each state lists only its available actions."""
    S = p.num_states
    na = p.num_actions.tolist()
    data = {
        "name": p.name,
        "num_actions": na,
        "transitions": [[p.transitions[s, a].tolist() for a in range(na[s])] for s in range(S)],
        "reward_means": [[float(p.reward_means[s, a]) for a in range(na[s])] for s in range(S)],
        "reward_scale": [[float(p.reward_scale[s, a]) for a in range(na[s])] for s in range(S)],
        "start_state": int(p.start_state),
        "steps": int(p.horizon),
        "discount": float(p.discount),
        "query_cost": float(p.query_cost),
        "regular_rl": bool(p.regular_rl),
        "transitions_known": bool(p.transitions_known),
        "rewards_known": bool(p.rewards_known),
        "transition_prior_alpha": float(p.suggested_transition_alpha),
    }
    if p.episode_length is not None:
        data["episode_length"] = int(p.episode_length)
    return data


def to_toml(data: dict) -> str:
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    return "".join(f"{k} = {value(v)}\n" for k, v in data.items())


def assert_same_problem(a, b):
    for field in ("num_actions", "transitions", "reward_means", "reward_scale"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    for field in ("start_state", "episode_length", "horizon", "discount", "query_cost", "regular_rl",
                  "transitions_known", "rewards_known", "suggested_transition_alpha", "name"):
        assert getattr(a, field) == getattr(b, field), field


SPECS = ["bandit:p=0.1;0.5;0.9", "late-fork:n=4", "early-fork:n=5,transitions=unknown", "double-loop:l=3",
         "random-mdp:seed=7", "random-mdp:seed=2,states=3,actions=6"]


@pytest.mark.parametrize("spec", SPECS)
@pytest.mark.parametrize("fmt", ["json", "toml"])
def test_file_round_trip(spec, fmt, tmp_path):
    prob = make_problem(spec)
    data = problem_to_data(prob)
    path = tmp_path / f"problem.{fmt}"
    path.write_text(json.dumps(data) if fmt == "json" else to_toml(data))
    loaded = load_problem(path)
    assert_same_problem(prob, loaded)
    again = make_problem(f"file:path={path}")  # through the spec grammar as well
    assert_same_problem(prob, again)
    assert optimal_expected_return(loaded) == pytest.approx(optimal_expected_return(prob))


def test_file_with_full_rectangular_rows_loads(tmp_path):
    # A state may also list all A actions; the entries of unavailable actions are ignored.
    path = tmp_path / "p.json"
    path.write_text(json.dumps({"num_actions": [2, 1], "transitions": [[[0, 1], [1, 0]], [[1, 0], [5, 5]]],
                                "reward_means": [[0.1, 0.2], [0.3, 9.0]], "episode_length": 2, "episodes": 3}))
    p = load_problem(path)
    assert p.horizon == 6 and p.reward_means.tolist() == [[0.1, 0.2], [0.3, 0.0]]


def test_example_problem_file_in_docs_loads():
    prob = make_problem(f"file:path={ROOT / 'docs' / 'example_problem.toml'}")
    assert prob.name == "example" and prob.num_actions.tolist() == [2, 1, 1]
    assert prob.episode_length == 2 and prob.horizon == 40 and prob.query_cost == 0.5
    assert prob.transitions_known and not prob.rewards_known
    assert optimal_expected_return(prob) == pytest.approx(20 * 0.9)
    assert random_expected_return(prob) == pytest.approx(20 * (0.9 + 0.8) / 2)


MINIMAL = {"num_actions": [1], "transitions": [[[1.0]]], "reward_means": [[0.5]]}


@pytest.mark.parametrize("change, match", [
    ({"num_actions": None}, r"missing required field 'num_actions'"),
    ({"transitions": None}, r"missing required field 'transitions'"),
    ({"reward_means": None}, r"give reward_means \(Bernoulli rewards\) or reward_levels and reward_probs"),
    ({"colour": "red"}, r"unknown field 'colour'; accepted fields: num_actions, transitions, reward_means, "),
    ({"num_actions": [1, "x"]}, r"num_actions must be a list of integers, each entry >= 1, got \(1, 'x'\)$"),
    ({"num_actions": []}, r"num_actions must be a list"),
    ({"num_actions": [True]}, r"num_actions must be a list of integers"),
    ({"num_actions": [2]}, r"reward_means\[0\] must list one entry per action of state 0 \(num_actions\[0\] = 2\)"),
    ({"num_actions": [1, 10**8]}, r"the transition table \[S, A, S\] = \[2, 100,000,000, 2\] would take 3.2 GB"),
    ({"reward_means": [[1.5]]}, r"reward_means must be probabilities in \[0, 1\]"),
    ({"reward_means": [[True]]}, r"reward_means must be a list of lists of numbers \(or leave it out\), got True at reward_means\[0\]\[0\]"),
    ({"reward_means": [["0.5"]]}, r"reward_means must be a list of lists of numbers \(or leave it out\), got '0.5' at reward_means\[0\]\[0\]"),
    ({"reward_means": [[[0.5]]]}, r"reward_means must be a list of lists of numbers \(or leave it out\), got \[0.5\] at reward_means\[0\]\[0\]"),
    ({"transitions": [[[0.5]]]}, r"transitions: each row .* must sum to 1"),
    ({"transitions": [[[1.0, 0.0]]]}, r"transitions\[0\]\[0\] must list S = 1 probabilities, got 2"),
    ({"transitions": [[[True]]]}, r"transitions must be a list of lists of lists of numbers, got True at "
                                  r"transitions\[0\]\[0\]\[0\]"),
    ({"transitions": [[1.0]]}, r"transitions must be a list of lists of lists of numbers, got 1.0 at transitions\[0\]\[0\]"),
    ({"reward_means": 0.5}, r"reward_means must be a list of lists of numbers \(or leave it out\), got 0.5$"),
    ({"reward_means": [[0.5], [0.5]]}, r"reward_means must be a list with one entry per state \(1 states\), got 2"),
    ({"reward_scale": [[1e7]]}, r"reward_scale must be a list of lists of numbers, each entry >= 0.0 and <= 1000000.0 "
                                r"\(or leave it out\), got 10000000.0 at reward_scale\[0\]\[0\]"),
    ({"reward_scale": [[10**400]]}, r"reward_scale must be .*, got 100000000000.*0000 at reward_scale\[0\]\[0\]"),
    ({"episodes": 3}, r"episodes needs episode_length"),
    ({"episodes": 3, "steps": 3, "episode_length": 1}, r"episodes or steps, not both"),
    ({"episodes": "x", "episode_length": 1}, r"episodes must be an integer, >= 1 and <= 10000000 \(or leave it out\), "
                                             r"got 'x'"),
    ({"episodes": 10**400, "episode_length": 1}, r"episodes must be an integer, >= 1 and <= 10000000 .*got 1000000"),
    ({"episodes": 10**7, "episode_length": 2}, r"10,000,000 episodes of 2 steps makes 20,000,000 steps, more than the "
                                               r"10,000,000 a run may take"),
    ({"steps": 2.5}, r"steps must be an integer, >= 1 and <= 10000000 \(or leave it out\), got 2.5"),
    ({"steps": 0}, r"steps must be an integer, >= 1"),
    ({"steps": True}, r"steps must be an integer"),
    ({"discount": "high"}, r"discount must be a number"),
    ({"discount": 2.0}, r"discount must be a number, > 0.0 and <= 1.0, got 2.0"),
    ({"query_cost": -1}, r"query_cost must be a number, >= 0.0 and <= 1000000.0, got -1.0"),
    ({"query_cost": 1e300}, r"query_cost must be a number, >= 0.0 and <= 1000000.0, got 1e\+300"),
    ({"start_state": 4}, r"start_state must be an integer in 0\.\.0"),
    ({"regular_rl": "no"}, r"regular_rl must be true or false"),
    ({"transition_prior_alpha": 0}, r"transition_prior_alpha must be a number, > 0.0 and <= 1000000.0 \(or leave it out\), got 0.0"),
    ({"name": ["x"]}, r"name must be a string \(or leave it out\), got \['x'\]"),
])
def test_bad_file_gives_a_clear_error(change, match, tmp_path):
    data = dict(MINIMAL)
    for k, v in change.items():
        if v is None:
            data.pop(k)
        else:
            data[k] = v
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=match) as info:
        load_problem(path)
    assert str(info.value).startswith("file: bad.json: ") and "\n" not in str(info.value)
    # Through the registry the same error arrives as a one-line spec/config error.
    with pytest.raises(ConfigError, match=match):
        make_problem(f"file:path={path}")


def test_bad_syntax_and_missing_files(tmp_path):
    bad_toml = tmp_path / "x.toml"
    bad_toml.write_text("num_actions = [1\n")
    with pytest.raises(ConfigError, match=r"x\.toml is not valid TOML"):
        load_problem(bad_toml)
    bad_json = tmp_path / "x.json"
    bad_json.write_text("{num_actions: 1}")
    with pytest.raises(ConfigError, match=r"x\.json is not valid JSON"):
        load_problem(bad_json)
    not_object = tmp_path / "y.json"
    not_object.write_text("[1, 2]")
    with pytest.raises(ConfigError, match=r"must hold one object"):
        load_problem(not_object)
    with pytest.raises(ConfigError, match=r"no such file"):
        load_problem(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match=r"is not a regular file"):
        load_problem(tmp_path)  # a directory
    with pytest.raises((ConfigError, SpecError), match=r"no such file"):
        make_problem(f"file:path={tmp_path / 'missing.json'}")
    with pytest.raises(SpecError, match=r"^file: key 'path' is required \(path to a .toml or .json problem file\)"):
        make_problem("file")  # not "no such file '.'"
    with pytest.raises(ConfigError, match=r"^file: give the problem file's path"):
        load_problem("")


@pytest.mark.parametrize("name, text, match", [
    ("dup.json", '{"num_actions": [1], "transitions": [[[1]]], "reward_means": [[0.5]], "num_actions": [1]}',
     r"dup.json is not valid JSON: key 'num_actions' is given twice in one object"),
    ("inner.json", '{"num_actions": [1], "transitions": [[[1]]], "reward_means": [[0.5]], "name": {"a": 1, "a": 2}}',
     r"key 'a' is given twice"),
    ("dup.toml", 'num_actions = [1]\nnum_actions = [1]\n', r"dup.toml is not valid TOML"),
    ("deep.json", "[" * 100_000 + "]" * 100_000, r"deep.json is nested too deeply to read as JSON"),
    ("deep.toml", "x = " + "[" * 100_000 + "]" * 100_000, r"deep.toml is nested too deeply to read as TOML"),
    ("digits.json", '{"steps": ' + "7" * 5000 + "}", r"digits.json is not valid JSON: a number has more than 4300 digits"),
    ("digits.toml", "steps = " + "7" * 5000, r"digits.toml is not valid TOML: a number has more than 4300 digits"),
    ("nan.json", '{"num_actions": [1], "transitions": [[[NaN]]], "reward_means": [[0.5]]}',
     r"transitions must be a list of lists of lists of numbers, got nan at transitions\[0\]\[0\]\[0\]"),
])
def test_hostile_files_give_one_line(name, text, match, tmp_path):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as info:
        load_problem(path)
    assert "\n" not in str(info.value) and len(str(info.value)) < 400


def test_binary_huge_and_unreadable_files(tmp_path):
    binary = tmp_path / "b.json"
    binary.write_bytes(b"\x00\xff\xfe{" * 10)
    with pytest.raises(ConfigError, match=r"b.json is not UTF-8 text \(byte 1 is 0xff\)"):
        load_problem(binary)
    huge = tmp_path / "huge.json"
    with open(huge, "wb") as f:
        f.truncate(16 * 2**20 + 1)  # sparse: no disk used
    with pytest.raises(ConfigError, match=r"huge.json is larger than 16 MiB, the most arlkit reads"):
        load_problem(huge)
    secret = tmp_path / "secret.json"
    secret.write_text("{}")
    secret.chmod(0)
    try:
        if not os.access(secret, os.R_OK):  # as root every file is readable: then only the case below
            with pytest.raises(ConfigError, match=r"cannot read .*secret.json.*: Permission denied"):
                load_problem(secret)
    finally:
        secret.chmod(0o600)


def test_an_os_error_while_reading_is_one_line(tmp_path, monkeypatch):
    # The error the OS gives for an unreadable file, raised where arlkit opens it (this also
    # covers root, who may read any file).
    path = tmp_path / "p.json"
    path.write_text("{}")

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(problem_file, "open_input", refuse)
    with pytest.raises(ConfigError, match=r"^file: cannot read '.*p.json': Permission denied$"):
        load_problem(path)


def test_the_documented_toml_example_loads(tmp_path):
    doc = (ROOT / "docs" / "foundation.md").read_text()
    block = doc.split("## Problem files", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    path = tmp_path / "doc.toml"
    path.write_text(block)
    prob = load_problem(path)
    assert_same_problem(prob, load_problem(ROOT / "docs" / "example_problem.toml"))


def test_an_agent_summary_cannot_overwrite_the_run_results():
    import attrs

    from arlkit import Agent, Decision

    class Boastful(Agent):
        def __init__(self, task):
            self.task = task

        def action_info(self, t, state):
            return Decision(False, 0), {}

        def summary(self):
            return {"return": 999.0, "queries": -1, "note": "hello"}

    @attrs.frozen
    class BoastfulConfig:
        def build(self, task, seed, oracle=None):
            return Boastful(task)

    res = run(make_problem("late-fork:n=2,episodes=4"), BoastfulConfig(), agent_name="boastful")
    out = res.to_dict()
    assert out["return"] == res.total_return == 0.0 and out["queries"] == 0 and out["note"] == "hello"
