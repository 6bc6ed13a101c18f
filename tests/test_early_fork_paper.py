"""Early Fork as the paper describes it (issue 21): querying its chains is worth its cost under
the agent's own prior at Table 1's cost and horizons, and the first build survives, unchanged,
as ``early-fork:rewards=scaled`` with the records made with it pinned to that name."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from arlkit import make_problem

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
#: Table 1's Early rows: (N, episodes).
EARLY_ROWS = {"Early4-30": (4, 30), "Early5-30": (5, 30), "Early4-50": (4, 50), "Early5-50": (5, 50)}
PRIOR = 0.5  # the generating prior's Beta(0.5, 0.5), which every agent of Table 1 uses


def _paths(problem):
    """Each fork action's path: the fork pair and then the chain's pairs, from the transitions."""
    s0 = problem.start_state
    paths = []
    for a in range(int(problem.num_actions[s0])):
        path, s = [(s0, a)], int(problem.transitions[s0, a].argmax())
        while s != s0:
            path.append((s, 0))
            s = int(problem.transitions[s, 0].argmax())
        paths.append(path)
    return paths


def value_of_querying(problem, draws=200_000, seed=0):
    """Prior-expected return of query-every-pair-once-then-commit minus never-query, per draw.

    Both policies face the same MDPs drawn from the agent's prior (every pair's mean ~ Beta(0.5,
    0.5); a step pays the pair's scale with that chance), with the transitions known.
    Query-then-commit walks chain A in episode 1 and chain B in episode 2 querying every step
    (one reward draw per pair), then takes the chain of the larger posterior-mean sum for the
    remaining episodes (ties to A). Never-query has no evidence and the prior makes the chains
    exchangeable, so it takes chain A throughout. Returns the per-draw differences of expected
    returns (the true means summed), so their mean estimates the value and their SD its noise."""
    rng = np.random.default_rng(seed)
    paths = _paths(problem)
    assert len(paths) == 2 and len(paths[0]) == len(paths[1]) == problem.steps_per_episode
    scale = np.array([[problem.reward_scale[s, a] for s, a in path] for path in paths])  # [2, N]
    T, c = problem.horizon // problem.steps_per_episode, problem.query_cost
    means = rng.beta(PRIOR, PRIOR, (draws, 2, scale.shape[1]))
    seen = rng.random(means.shape) < means  # the one queried reward of every pair, as 0/1
    posterior = ((PRIOR + seen) / (2 * PRIOR + 1) * scale).sum(-1)  # [draws, 2]
    chain_value = (means * scale).sum(-1)  # what an episode on each chain pays in expectation
    chosen = np.where(posterior[:, 1] > posterior[:, 0], chain_value[:, 1], chain_value[:, 0])
    query_then_commit = chain_value.sum(-1) + (T - 2) * chosen - c * scale.size
    never_query = T * chain_value[:, 0]
    return query_then_commit - never_query


@pytest.mark.parametrize("row", list(EARLY_ROWS))
def test_querying_the_chains_pays_under_the_prior_on_every_early_row(row):
    """The paper's caption: "In Early Fork, the agent should query everywhere". With the new
    build that holds under the agent's own prior at c = 0.5: the exact values are 3.66, 3.61,
    9.13, 9.77 (E4-30, E5-30, E4-50, E5-50; (T-2) E|Bin(2N, 1/2) - N| / 4 - N). The estimate
    over 200,000 draws has an SE of about 0.02-0.04; it must be positive by 5 SEs."""
    n, episodes = EARLY_ROWS[row]
    gain = value_of_querying(make_problem(f"early-fork:n={n}", episodes=episodes, cost=0.5))
    mean, se = gain.mean(), gain.std(ddof=1) / np.sqrt(gain.size)
    assert mean - 5 * se > 0, (row, mean, se)


@pytest.mark.parametrize("row", list(EARLY_ROWS))
def test_querying_did_not_pay_on_the_scaled_build(row):
    """The same computation on the first build (rewards scaled by 1/N, levels {0, 1/N}): what
    the issue found, -2.1 / -3.3 / -0.7 / -2.1 (exact: the new build's information value
    divided by N, less the same cost N). The test above can fail: here it would."""
    n, episodes = EARLY_ROWS[row]
    gain = value_of_querying(make_problem(f"early-fork:n={n},rewards=scaled", episodes=episodes, cost=0.5))
    mean, se = gain.mean(), gain.std(ddof=1) / np.sqrt(gain.size)
    assert mean + 5 * se < 0, (row, mean, se)


def test_the_estimate_agrees_with_the_exact_value():
    """The closed form the docstrings quote: the posterior picks the chain with more observed
    ones, the pick's expected gain over chain A is E|K_A - K_B| / 4 a step with K ~ Bin(N, 1/2)
    each, and K_A - K_B + N ~ Bin(2N, 1/2)."""
    from math import comb

    for row, (n, episodes) in EARLY_ROWS.items():
        spread = sum(abs(k - n) * comb(2 * n, k) for k in range(2 * n + 1)) / 4 ** n
        exact = (episodes - 2) * spread / 4 - 0.5 * (2 * n)  # the cost of 2N queries
        gain = value_of_querying(make_problem(f"early-fork:n={n}", episodes=episodes, cost=0.5))
        se = gain.std(ddof=1) / np.sqrt(gain.size)
        assert abs(gain.mean() - exact) < 4 * se, (row, gain.mean(), exact, se)


# --- the first build, kept as rewards=scaled ----------------------------------------------------
def _committed_records():
    for path in sorted(RESULTS.rglob("*.jsonl")):
        for line in path.read_text().splitlines():
            if line.strip():
                yield path, json.loads(line)


def test_every_committed_early_fork_record_names_its_build():
    """Records made before the rebuild used the scaled build; their specs say so
    (scripts/pin_early_fork_records.py), so reading or resuming them means what it meant."""
    sys.path.insert(0, str(ROOT / "scripts"))
    import pin_early_fork_records as pin

    assert pin.pin_spec("early-fork:n=4,transitions=unknown") == "early-fork:n=4,transitions=unknown,rewards=scaled"
    assert pin.pin_spec("early-fork") == "early-fork:rewards=scaled"
    assert pin.pin_spec("early-fork:n=4,rewards=paper") == "early-fork:n=4,rewards=paper"
    assert pin.pin_spec("late-fork:n=4") == "late-fork:n=4"
    assert pin.main(["--check", str(RESULTS)]) == 0
    early = [(p, r) for p, r in _committed_records() if str(r.get("env_spec", "")).startswith("early-fork")]
    assert early, "no Early Fork record under docs/results"
    for path, rec in early:
        assert "rewards=" in rec["env_spec"], (path, rec["key"])


def test_an_old_recorded_run_is_reproduced_by_the_scaled_build():
    """One run of the small-budget Table 1 (docs/results/table1, recorded before the rebuild,
    bamcp++ at 5,000 simulations, 1 query) rerun from its pinned record: the same return,
    queries and resolved configuration."""
    from arlkit.experiments.execute import execute_cell

    records = {r["key"]: r for p, r in _committed_records() if p.parent.name == "table1"}
    old = records["Early4-30|BAMCP++ defaults||1"]
    assert old["env_spec"].endswith(",rewards=scaled")
    cell = {k: old[k] for k in ("key", "experiment", "group", "agent", "point", "group_point", "rep", "seed",
                                "env_spec", "agent_spec", "episodes", "steps", "cost", "mode")}
    new = execute_cell({**cell, "record": [], "chunk_sims": 0})
    assert (new["return"], new["earned"], new["queries"]) == (old["return"], old["earned"], old["queries"])
    # Keys the planner and the environment gained after the record was made, at their
    # defaults (the same search on the same problem):
    added_since = {"agent": {"threads": 1}, "env": {"pays": "last"}}
    trimmed = dict(new["config"])
    for part, added in added_since.items():
        got = dict(trimmed[part])
        assert {k: got.pop(k) for k in added if k not in old["config"][part]} == {
            k: v for k, v in added.items() if k not in old["config"][part]}
        trimmed[part] = got
    assert trimmed == old["config"]
    # The paper's build is another problem: the same run earns differently there.
    paper = execute_cell({**cell, "env_spec": old["env_spec"].replace(",rewards=scaled", ""), "record": [],
                          "chunk_sims": 0})
    assert paper["config"]["env"]["rewards"] == "paper" and paper["earned"] != old["earned"]


# --- Table 1's Fork rows: both readings of the transitions ---------------------------------------
@pytest.mark.parametrize("name", ["table1", "tune"])
def test_table1_forks_take_the_transitions_as_a_variable_known_by_default(name):
    from arlkit.experiments import load_experiment, plan

    exp = load_experiment(name)
    forks = [g.name for g in exp.groups if g.name.startswith(("Late", "Early"))]
    assert len(forks) == 8
    for overrides, want in (({}, "transitions=known"), ({"transitions": "unknown"}, "transitions=unknown")):
        cells = plan(exp, "smoke", overrides=overrides, groups=forks)
        assert cells and all(want in c.env_spec for c in cells), {c.env_spec for c in cells}
        early = {c.env_spec for c in cells if c.group.startswith("Early")}
        assert early and all("rewards=paper" in spec for spec in early)  # the records name their build
    rand = plan(exp, "smoke", overrides={"transitions": "known"}, groups=[exp.groups[0].name])
    assert all(c.env_spec.startswith("random-mdp") and "transitions" not in c.env_spec for c in rand)


def _chains(result, n):
    """Each episode's chain, ``A`` or ``B``, from the fork's actions."""
    return "".join("A" if a == 0 else "B" for a in np.asarray(result.actions)[::n])


def test_where_chain_a_pays_decides_whether_the_bayes_optimal_policy_takes_it():
    """Taking chain A on one Early Fork is not a test of Bayes-optimality: the three placements
    of the paying step (``pays``) are equally likely under the agent's prior, so the exact
    Bayes-optimal policy acts the same on each until a query answers (same V*(prior)), and it
    queries chain A's last step (a query there is worth as much as one at the fork: nothing
    uses the answer before the next fork). Where the last step pays it sees 1 and stays on
    chain A; where the fork pays it sees 0 and, rationally, leaves chain A for good."""
    from arlkit import make_agent_config, run

    n, episodes = 2, 10  # the smallest Early Fork where querying pays (n = 2: first and last coincide)
    agent = make_agent_config("bayes-optimal")
    runs = {pays: run(make_problem(f"early-fork:n={n},episodes={episodes},pays={pays}"), agent, seed=0)
            for pays in ("last", "fork")}
    assert _chains(runs["last"], n) == "A" * episodes
    assert float(runs["last"].total_return) == episodes - 0.5
    # Episode 1 on chain A earns the fork's 1 unseen; the query at the chain's last step sees 0.
    assert _chains(runs["fork"], n) == "A" + "B" * (episodes - 1)
    assert float(runs["fork"].total_return) == 1.0 - 0.5
    assert runs["last"].extra["prior_value"] == runs["fork"].extra["prior_value"]
    queried = {pays: [(int(t), int(np.asarray(r.states)[t])) for t in np.flatnonzero(np.asarray(r.queried))]
               for pays, r in runs.items()}
    assert queried["last"] == queried["fork"] == [(n - 1, n - 1)]
