"""Per-pair priors: from agent specs (a list per state-action pair) and from problem files
(a prior table), and the one-line errors for a wrong shape or a non-positive pseudo-count."""

from __future__ import annotations

import json

import numpy as np
import pytest

from arlkit import make_agent_config, make_problem
from arlkit.agents.base import build_belief
from arlkit.cli import main
from arlkit.errors import ConfigError
from arlkit.registry import get_registry


def belief(agent_spec: str, env: str):
    problem = env if not isinstance(env, str) else make_problem(env)
    return build_belief(get_registry(), make_agent_config(agent_spec), problem.task())


def one_line_error(capsys, argv) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("arlkit: error: "), captured.err
    return err


# --- from specs ----------------------------------------------------------------------------------
def test_reward_prior_per_pair_from_a_spec():
    b = belief("psrl:reward_alpha=4;0.5,reward_beta=0.5;4", "bandit")
    np.testing.assert_array_equal(b.rewards.alpha, [[4.0, 0.5]])
    np.testing.assert_array_equal(b.rewards.beta, [[0.5, 4.0]])
    # One number is every pair, as before.
    b = belief("psrl:reward_alpha=2", "late-fork:n=2")
    np.testing.assert_array_equal(b.rewards.alpha, 2.0)
    np.testing.assert_array_equal(b.rewards.beta, 0.5)


def test_late_fork_lists_follow_the_padded_state_action_table():
    # Late Fork(2): 3 states, A = 2; row-major [S, A]; the entries of the unavailable second
    # action of states 0 and 1 are ignored (but must still be positive numbers).
    b = belief("bamcp:reward_alpha=1;9;1;9;3;0.25", "late-fork:n=2")
    np.testing.assert_array_equal(b.rewards.alpha, [[1, 9], [1, 9], [3, 0.25]])


def test_transition_prior_per_pair_and_per_entry_from_a_spec():
    env = "late-fork:n=1,transitions=unknown"  # S = 2, A = 2
    b = belief("psrl:transition_alpha=1;2;3;4", env)
    np.testing.assert_array_equal(b.transitions.counts[:, :, 0], [[1, 2], [3, 4]])
    np.testing.assert_array_equal(b.transitions.counts[:, :, 1], [[1, 2], [3, 4]])
    b = belief("psrl:transition_alpha=1;2;3;4;5;6;7;8", env)
    np.testing.assert_array_equal(b.transitions.counts, np.arange(1, 9).reshape(2, 2, 2))
    b = belief("psrl", env)  # auto: the environment's symmetric 0.5
    np.testing.assert_array_equal(b.transitions.counts, 0.5)


@pytest.mark.parametrize("agent, match", [
    ("psrl:reward_alpha=4;0.5;1", r"^arlkit: error: beta-bernoulli: reward_alpha lists 3 values; give 1 \(every "
                                  r"pair\) or S\*A = 2 \(one per state-action pair, row-major over \[S, A\] = "
                                  r"\[1, 2\]\) for bandit"),
    ("psrl:reward_beta=0.5;0", r"^arlkit: error: beta-bernoulli: reward_beta must be a list of numbers .*each "
                               r"entry > 0.0 and <= 1000000.0 \(or auto\), got \(0.5, 0.0\)$"),
    ("psrl:reward_alpha=-1", r"^arlkit: error: beta-bernoulli: reward_alpha must be .*got -1.0$"),
    ("bamcp:reward_alpha=1e7", r"reward_alpha must be .*<= 1000000.0"),
])
def test_bad_reward_prior_is_one_line_exit_2(capsys, agent, match):
    err = one_line_error(capsys, ["run", "--env", "bandit", "--agent", agent])
    assert __import__("re").search(match, err), err


def test_bad_transition_prior_is_one_line_exit_2(capsys):
    err = one_line_error(capsys, ["run", "--env", "late-fork:n=1,transitions=unknown", "--agent",
                                  "psrl:transition_alpha=1;2;3"])
    assert err == ("arlkit: error: dirichlet: transition_alpha lists 3 values; give 1 (every pair), S*A = 4 (one "
                   "per state-action pair, row-major over [S, A] = [2, 2]) or S*A*S = 8 (row-major over [2, 2, 2]) "
                   "for late-fork:n=1")
    err = one_line_error(capsys, ["run", "--env", "late-fork:n=1,transitions=unknown", "--agent",
                                  "psrl:transition_alpha=1;nan"])
    assert "transition_alpha must be a list of numbers" in err


# --- from problem files --------------------------------------------------------------------------
BANDIT = {"num_actions": [2], "transitions": [[[1.0], [1.0]]], "reward_means": [[0.2, 0.8]],
          "episode_length": 1, "episodes": 200, "transitions_known": True}
CHAIN = {"num_actions": [2, 1], "transitions": [[[0.5, 0.5], [1.0, 0.0]], [[1.0, 0.0]]],
         "reward_means": [[0.5, 0.5], [0.5]], "episode_length": 2, "episodes": 3}


def write(tmp_path, data, name="p.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def test_file_prior_tables_are_the_agents_default(tmp_path):
    path = write(tmp_path, dict(BANDIT, reward_prior_alpha=[[4, 0.5]], reward_prior_beta=[[0.5, 4]]))
    b = belief("psrl", f"file:path={path}")
    np.testing.assert_array_equal(b.rewards.alpha, [[4.0, 0.5]])
    np.testing.assert_array_equal(b.rewards.beta, [[0.5, 4.0]])
    # A spec key overrides the file's table for its half of the prior only.
    b = belief("psrl:reward_alpha=1", f"file:path={path}")
    np.testing.assert_array_equal(b.rewards.alpha, 1.0)
    np.testing.assert_array_equal(b.rewards.beta, [[0.5, 4.0]])
    # Only one half given: the other is 0.5.
    b = belief("psrl", f"file:path={write(tmp_path, dict(BANDIT, reward_prior_beta=[[3, 2]]), 'q.json')}")
    np.testing.assert_array_equal(b.rewards.alpha, 0.5)
    np.testing.assert_array_equal(b.rewards.beta, [[3.0, 2.0]])


def test_file_transition_prior_table(tmp_path):
    # State 1 lists one action; its row for the missing action is padded inertly.
    path = write(tmp_path, dict(CHAIN, transition_prior=[[[1, 2], [3, 4]], [[5, 6]]]))
    problem = make_problem(f"file:path={path}")
    np.testing.assert_array_equal(problem.transition_prior[1, 0], [5, 6])
    b = belief("psrl", problem)
    np.testing.assert_array_equal(b.transitions.counts[0], [[1, 2], [3, 4]])
    np.testing.assert_array_equal(b.transitions.counts[1, 0], [5, 6])


@pytest.mark.parametrize("change, match", [
    ({"reward_prior_alpha": [[4, 0.5, 1]]}, r"reward_prior_alpha\[0\] must list one entry per action of state 0"),
    ({"reward_prior_alpha": [[4], [1]]}, r"reward_prior_alpha must be a list with one entry per state \(1 states\)"),
    ({"reward_prior_beta": [[0.5, 0]]}, r"reward_prior_beta must be .*each entry > 0.0.*got 0.0 at "
                                        r"reward_prior_beta\[0\]\[1\]"),
    ({"reward_prior_beta": [[0.5, -1]]}, r"reward_prior_beta must be .*got -1.0"),
    ({"reward_prior_alpha": [[1, 2e6]]}, r"reward_prior_alpha must be .*<= 1000000.0"),
    ({"transition_prior": [[[1], [0]]]}, r"transition_prior must be .*each entry > 0.0.*got 0.0"),
    ({"transition_prior": [[[1, 1], [1]]]}, r"transition_prior\[0\]\[0\] must list S = 1 pseudo-counts, got 2"),
    ({"transition_prior": [[[1], [1]]], "transition_prior_alpha": 0.3},
     r"give transition_prior \(per row\) or transition_prior_alpha \(every row\), not both"),
])
def test_bad_file_prior_is_one_line_exit_2(capsys, tmp_path, change, match):
    path = write(tmp_path, dict(BANDIT, **change))
    with pytest.raises(ConfigError, match=match):
        make_problem(f"file:path={path}")
    one_line_error(capsys, ["run", "--env", f"file:path={path}", "--agent", "psrl"])


def test_problem_checks_its_prior_tables():
    base = make_problem("bandit")
    import attrs

    with pytest.raises(ConfigError, match=r"reward_prior must have shape \[1, 2, 2\], got \[1, 2\]"):
        attrs.evolve(base, reward_prior=np.ones((1, 2)))
    with pytest.raises(ConfigError, match=r"reward_prior must be > 0 .*reward_prior\[0, 1, 0\] is 0.0"):
        attrs.evolve(base, reward_prior=[[[1, 1], [0, 1]]])
    with pytest.raises(ConfigError, match=r"transition_prior must be > 0 .*is nan"):
        attrs.evolve(base, transition_prior=[[[np.nan], [1.0]]])


def test_random_mdp_prior_is_its_generating_prior():
    b = belief("psrl", "random-mdp:seed=1,reward_alpha=2")
    np.testing.assert_array_equal(b.rewards.alpha, 2.0)
    np.testing.assert_array_equal(b.rewards.beta, 2.0)
    np.testing.assert_array_equal(belief("psrl", "random-mdp:seed=1").rewards.alpha, 0.5)


# --- the Section 3.2 demonstration from the command line ------------------------------------------
def test_pathology_demo_with_a_bad_prior_from_the_cli(capsys):
    # Beta(4, 0.5) on the worse arm, Beta(0.5, 4) on the better: PSRL never queries, so the
    # prior never moves, and it pulls the worse arm (0.2 a trial): about 40 of the 160 available
    # (SD of the total about 5.7; 60 is 3.5 SDs above).
    argv = ["run", "--env", "bandit:trials=200", "--agent", "psrl:reward_alpha=4;0.5,reward_beta=0.5;4", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["queries"] == 0 and out["earned"] < 60
    assert out["reward_alpha"] == [[4.0, 0.5]] and out["reward_beta"] == [[0.5, 4.0]]
    assert main(argv[:4] + ["first-n:n=3", "--json"]) == 0  # a querying learner escapes
    assert json.loads(capsys.readouterr().out)["return"] > 100
