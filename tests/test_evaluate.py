"""``arlkit evaluate``: an agent's gap to the Bayes-optimal policy, paired by problem draw."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import arlkit
from arlkit.cli import main

ROOT = Path(__file__).resolve().parents[1]
_SCRIPT = Path(sys.executable).with_name("arlkit")
ARLKIT = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "arlkit.cli"]

KEYS = {"return", "bayes_optimal", "diff", "se", "ratio", "queries", "prior_value", "draws", "episodes", "agent",
        "env"}


def test_the_bayes_optimal_agent_has_no_gap_to_itself():
    """The agent's mean return over draws estimates the mean of the exact expectations it is
    paired with, so the difference has mean 0; 3 SE is a 0.3 % two-sided test under the
    normal approximation (200 draws), with fixed seeds."""
    res = arlkit.evaluate("bandit", "bayes-optimal", episodes=20, draws=200, seed=1)
    assert isinstance(res, arlkit.EvaluateResult)
    assert res.draws == 200 and res.returns.shape == res.bayes_returns.shape == (200,)
    assert res.se > 0.05  # the runs are random: a real test, not 0 == 0
    assert abs(res.diff) <= 3 * res.se, (res.diff, res.se)
    # The mean of exact expectations over prior draws estimates V*(prior) too.
    assert abs(res.mean_bayes - res.prior_value) <= 4 * res.bayes_returns.std(ddof=1) / math.sqrt(200)
    assert res.queries.mean() == pytest.approx(res.bayes_queries.mean(), abs=0.5)


def test_random_is_well_below_the_bayes_optimal_policy():
    res = arlkit.evaluate("bandit", "random", episodes=30, draws=100, seed=0)
    # Random earns (p1 + p2)/2 per trial, about 0.5 T = 15; Bayes about 0.6 T over the prior.
    assert res.ratio < 0.9 and res.diff + 3 * res.se < 0
    assert res.queries.sum() == 0
    again = arlkit.evaluate("bandit", "first-n", episodes=30, draws=100, seed=0)
    assert np.array_equal(again.bayes_returns, res.bayes_returns)  # paired: the same draws


def test_late_fork_draws_every_pair_the_prior_leaves_unknown():
    res = arlkit.evaluate("late-fork:n=1", "bayes-optimal", episodes=4, draws=30, seed=2)
    assert res.steps == 8 and res.episodes == 4 and abs(res.diff) <= 3 * res.se + 1e-12
    # The unavoidable step's mean is drawn too (the agent does not know it is 0).
    assert res.prior_value == pytest.approx(4.0)  # 0.5 per unavoidable step and per fork, no query pays


def _cli(*args):
    env = dict(os.environ)
    env.pop("ARLKIT_PLUGINS", None)
    return subprocess.run(ARLKIT + ["evaluate", *args], capture_output=True, text=True, timeout=300, env=env,
                          cwd=ROOT)


def test_the_numbers_do_not_depend_on_the_number_of_workers():
    args = ("--env", "bandit", "--agent", "first-n:n=2", "--episodes", "10", "--draws", "6", "--seed", "4",
            "--json")
    one, two = _cli(*args, "--workers", "1"), _cli(*args, "--workers", "2")
    assert one.returncode == 0 and two.returncode == 0, (one.stderr, two.stderr)
    a, b = json.loads(one.stdout), json.loads(two.stdout)
    assert a == b
    assert KEYS <= set(a) and a["draws"] == 6 and a["episodes"] == 10 and a["agent"] == "first-n:n=2"
    assert a["env"] == "bandit" and a["diff"] == pytest.approx(a["return"] - a["bayes_optimal"])


def test_text_output(capsys):
    assert main(["evaluate", "--env", "bandit", "--agent", "random", "--episodes", "5", "--draws", "3"]) == 0
    out = capsys.readouterr().out
    assert "agent return" in out and "Bayes-optimal" in out and "V*(prior)" in out and "SE" in out


@pytest.mark.parametrize("args, needle", [
    (["--env", "bandit", "--agent", "random", "--draws", "0"], "--draws: must be an integer 1..100000"),
    (["--env", "nosuch", "--agent", "random"], "unknown environment 'nosuch'"),
    (["--env", "random-mdp", "--agent", "random"], "does not reveal its transitions"),
    (["--env", "late-fork:transitions=unknown", "--agent", "random"], "does not reveal its transitions"),
    (["--env", "bandit", "--agent", "random", "--episodes", "200"], "over the budget max_states=5,000,000"),
    (["--env", "bandit", "--agent", "nosuch"], "unknown agent 'nosuch'"),
    (["--env", "bandit", "--agent", "random", "--reference", "random"], "not an exact solver"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, args, needle):
    assert main(["evaluate", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
