"""Section 3.2's pathologies: posterior sampling and optimism never query, so never learn.

The bad prior: on the bandit p = (0.2, 0.8), Beta(4, 0.5) on the worse arm 0 (prior mean
0.89) and Beta(0.5, 4) on the better arm 1 (0.11), given per pair in the agent's spec, as
from the command line (``psrl:reward_alpha=4;0.5,reward_beta=0.5;4``).
"""

from __future__ import annotations

import numpy as np
import pytest

from arlkit import make_agent_config, make_problem, run
from arlkit.registry import get_registry

TRIALS = 200
BAD_ALPHA = [[4.0, 0.5]]
BAD_BETA = [[0.5, 4.0]]


# The bad prior, per arm, in the spec grammar (one number per state-action pair).
BAD_PRIOR = "reward_alpha=4;0.5,reward_beta=0.5;4"


def WithPrior(spec):
    """The agent ``spec`` with the bad reward prior."""
    return make_agent_config(f"{spec}{',' if ':' in spec else ':'}{BAD_PRIOR}")


def bandit():
    return make_problem("bandit:p=0.2;0.8", episodes=TRIALS)


def test_registered_under_pathologies():
    agents = get_registry().components("agent")
    assert agents["psrl"].plugin == "pathologies"
    assert agents["optimistic"].plugin == "pathologies"


@pytest.mark.parametrize("spec", ["psrl", "optimistic", "optimistic:bonus=0"])
def test_bad_prior_never_queries_never_learns(spec):
    problem = bandit()
    for seed in range(3):
        res = run(problem, WithPrior(spec), seed=seed)
        assert res.queries == 0 and not res.queried.any()
        # The reward belief is the prior, untouched after 200 trials.
        assert res.extra["reward_alpha"] == BAD_ALPHA and res.extra["reward_beta"] == BAD_BETA
        # So it keeps choosing the worse arm. PSRL picks arm 1 when a Beta(0.5, 4) draw beats a
        # Beta(4, 0.5) draw: probability 0.002, so 0.4 of 200 pulls expected; P(> 5) < 1e-6.
        # Optimism (bonus b <= 1): 0.89 + b/2.1 > 0.11 + b/2.1 (both clipped at 1 only when
        # b >= 1.86, see below), so it never pulls arm 1.
        pulls_good = int((res.actions == 1).sum())
        assert pulls_good <= (5 if spec == "psrl" else 0)
        # It earns the worse arm's 0.2 a trial (SD of the total ~5.7), not the 0.8 available.
        assert res.earned < 0.3 * TRIALS


def test_a_large_bonus_makes_every_arm_look_perfect_and_still_never_queries():
    # bonus 3: both upper means clip to 1, a tie broken at random every trial. It earns the
    # random rate 0.5 (SD of the total 7.1), never the 0.8 available: 130 is 4 SDs above 100.
    res = run(bandit(), WithPrior("optimistic:bonus=3"), seed=0)
    assert res.queries == 0 and res.extra["reward_alpha"] == BAD_ALPHA
    assert res.earned < 0.65 * TRIALS


def test_a_querying_learner_escapes_the_same_trap():
    # First-N has no prior; three queries per arm (6 in all) find the better arm: the mean
    # of 3 draws from Bernoulli(0.8) beats that of Bernoulli(0.2) in most runs.
    res = [run(bandit(), make_agent_config("first-n:n=3"), seed=s) for s in range(10)]
    assert np.mean([r.total_return for r in res]) > 0.6 * TRIALS
    assert np.mean([r.total_return for r in res]) > 2 * np.mean(
        [run(bandit(), WithPrior("psrl"), seed=s).total_return for s in range(10)])


@pytest.mark.parametrize("spec", ["psrl", "optimistic"])
def test_symmetric_prior_earns_the_random_rate_on_late_fork(spec):
    # With the symmetric Beta(0.5, 0.5) prior the fork's arms look alike forever: a fresh
    # coin (PSRL: a posterior draw; optimism: a tie) each episode, so 15 of 30 on average.
    # SD per run 2.74, 20 seeds: SE 0.61; 2.5 is four SEs.
    problem = make_problem("late-fork:n=4", episodes=30)
    res = [run(problem, make_agent_config(spec), seed=s) for s in range(20)]
    assert all(r.queries == 0 for r in res)
    assert abs(np.mean([r.total_return for r in res]) - 15.0) < 2.5
    assert res[0].extra["plans"] == 30  # one plan per episode


def test_transitions_are_still_learned():
    # Next states are always seen: the transition belief moves though the reward belief cannot.
    problem = make_problem("random-mdp:seed=1,steps=60")
    cfg = make_agent_config("psrl")
    agent = cfg.build(problem.task(), 0)
    before = agent.belief.transitions.counts.copy()
    res = run(problem, cfg, seed=0)
    assert res.queries == 0
    agent = cfg.build(problem.task(), 0)
    s = problem.start_state
    rng = np.random.default_rng(0)
    for t in range(problem.horizon):
        d = agent.act(t, s)
        out = problem.step(t, s, d.query, d.action, rng)
        agent.observe(t, s, d, out.observed_reward, out.next_state, out.episode_end)
        s = out.next_state
    assert agent.belief.transitions.counts.sum() == pytest.approx(before.sum() + problem.horizon - 1)
    assert np.array_equal(agent.belief.rewards.alpha, np.full_like(agent.belief.rewards.alpha, 0.5))


def test_replan_every_and_bad_values(capsys):
    problem = make_problem("random-mdp:seed=2,steps=40")
    res = run(problem, make_agent_config("psrl:replan_every=10"), seed=0)
    assert res.extra["plans"] == 4
    from arlkit.cli import main

    assert main(["run", "--env", "bandit", "--agent", "optimistic:bonus=-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bonus must be" in err
