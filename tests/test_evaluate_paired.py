"""``arlkit evaluate`` with several agents (paired by draw and run seed), ``--label`` and
``--ablate``; the inspector's reason for an unknown SE."""

import json
import math

import numpy as np
import pytest

import arlkit
from arlkit.cli import main
from arlkit.evaluation import ablate, ablation_variants, evaluate_agents, t_quantile_975
from arlkit.explain import VOI, value_of_information

SMALL = dict(episodes=10, draws=24, seed=3)


def test_every_agent_runs_on_the_same_draws_and_seeds_as_alone():
    """The comparison's rows are what each agent gets evaluated alone (bit for bit): the same
    draws and the same run seed per draw, whatever runs beside it."""
    both = evaluate_agents("bandit", ["first-n:n=1", "random", "first-n:n=3"], **SMALL)
    assert both.labels == ("first-n:n=1", "random", "first-n:n=3")
    for res in both.results:
        alone = arlkit.evaluate("bandit", res.agent, **SMALL)
        assert np.array_equal(alone.returns, res.returns) and np.array_equal(alone.queries, res.queries)
        assert np.array_equal(alone.bayes_returns, res.bayes_returns)
    assert not np.array_equal(both.results[0].returns, both.results[2].returns)  # a real comparison


def test_the_paired_difference_is_the_mean_of_per_draw_differences_with_a_t_interval():
    comp = evaluate_agents("bandit", ["first-n:n=1", "first-n:n=3"], **SMALL)
    d = comp.results[1].returns - comp.results[0].returns
    paired = comp.paired(1)
    assert paired.mean == pytest.approx(d.mean()) and paired.draws == 24
    assert paired.se == pytest.approx(d.std(ddof=1) / math.sqrt(24)) and paired.se > 0
    # Student t with 23 degrees of freedom: 2.069 (the standard table)
    assert paired.high - paired.mean == pytest.approx(2.069 * paired.se)
    assert paired.mean - paired.low == pytest.approx(2.069 * paired.se)
    assert comp.paired(0).mean == 0.0 and comp.paired(0).se == 0.0
    # Three extra queries at c = 0.5 on a 10-trial bandit cost more than they earn: the interval says so.
    assert paired.high < 0


@pytest.mark.parametrize("df, table", [(30, 2.042), (40, 2.021), (60, 2.000), (120, 1.980), (10_000, 1.960)])
def test_t_quantile_beyond_the_table_follows_the_published_values(df, table):
    assert t_quantile_975(df) == pytest.approx(table, abs=6e-4)


def test_cli_table_labels_and_json_per_draw_arrays(capsys):
    args = ["evaluate", "--env", "bandit", "--agent", "first-n:n=1", "--label", "three=first-n:n=3",
            "--episodes", "10", "--draws", "24", "--seed", "3"]
    assert main(args) == 0
    out = capsys.readouterr().out
    rows = {}
    for line in out.splitlines():
        if line.split():
            rows.setdefault(line.split()[0], line)
    assert "diff to first-n:n=1" in out and rows["first-n:n=1"].rstrip().endswith("-")
    assert "SE" in rows["three"] and "95% [" in rows["three"] and "three = first-n:n=3" in out
    assert main(args + ["--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    first, three = data["agents"]
    assert (first["label"], three["label"], three["agent"]) == ("first-n:n=1", "three", "first-n:n=3")
    assert len(three["per_draw"]["returns"]) == len(data["per_draw"]["bayes_returns"]) == 24
    d = np.array(three["per_draw"]["returns"]) - np.array(first["per_draw"]["returns"])
    assert three["paired_to_first"]["mean"] == pytest.approx(d.mean())
    assert three["paired_to_first"]["se"] == pytest.approx(d.std(ddof=1) / math.sqrt(24))
    assert three["ratio"] == pytest.approx(np.mean(three["per_draw"]["returns"]) / data["bayes_optimal"])


def test_one_agent_json_has_its_per_draw_arrays(capsys):
    assert main(["evaluate", "--env", "bandit", "--agent", "random", "--episodes", "5", "--draws", "4",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    arrays = data["per_draw"]
    assert {k: len(v) for k, v in arrays.items()} == {"returns": 4, "queries": 4, "bayes_returns": 4,
                                                     "bayes_queries": 4}
    assert data["diff"] == pytest.approx(np.mean(arrays["returns"]) - np.mean(arrays["bayes_returns"]))


@pytest.mark.parametrize("args, needle", [
    ([], "evaluate needs --agent SPEC"),
    (["--agent", "random", "--agent", "random"], "the agent 'random' is given twice"),
    (["--agent", "random", "--label", "random=first-n"], "the agent 'random' is given twice"),
    (["--label", "first-n:n=2"], "--label: must be NAME=SPEC"),
    (["--label", "a b=random"], "may hold only letters"),
    (["--label", "x=nosuch"], "unknown agent 'nosuch'"),
    (["--ablate", "bamcp++", "--agent", "random"], "give it without --agent"),
    (["--ablate", "bamcp++:sims=50"], "uses every one of bamcp++'s default parts"),
    (["--ablate", "random"], "is not composed of parts"),
    (["--ablate", "bamcp:rollout=nosuch"], "nosuch"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, args, needle):
    assert main(["evaluate", "--env", "bandit", "--episodes", "5", "--draws", "2", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err


def test_ablation_variants_swap_one_part_at_a_time_to_the_presets():
    preset, variants = ablation_variants("bamcp++:sims=300,selection=minmax,rollout=random")
    assert preset == "bamcp++"
    assert [swap for swap, _ in variants] == [("selection", "minmax", "ucb (u_scale=depth)"),
                                              ("rollout", "random", "episodic (learn_from=estimates)")]
    # each variant keeps the other part and the non-part keys
    assert [text for _, text in variants] == ["bamcp++:sims=300,rollout=random", "bamcp++:sims=300,selection=minmax"]
    # a part's own key away from the preset's is a part of one's own too; one at its default is not
    _, variants = ablation_variants("bamcp:u=2,backup=mean")
    assert [(swap, text) for swap, text in variants] == [(("selection", "ucb (u=2)", "ucb"), "bamcp")]


def test_ablation_reports_each_swap_against_the_spec_on_the_same_draws():
    abl = ablate("bandit", "first-n:n=3", **SMALL)
    assert abl.swaps == (("query", "first-n (n=3)", "first-n"),)
    spec, variant = abl.comparison.results
    assert np.array_equal(variant.returns, arlkit.evaluate("bandit", "first-n", **SMALL).returns)
    d_ratio, d_queries = abl.moved(0)
    assert d_ratio == pytest.approx(variant.ratio - spec.ratio) and d_ratio > 0
    assert d_queries == pytest.approx(variant.queries.mean() - spec.queries.mean()) and d_queries < 0


def test_unknown_se_says_the_edge_has_one_visit():
    info = {"root_q": np.array([[0.4, 0.5], [0.2, 0.7]]), "root_visits": np.array([[30, 12], [9, 1]]),
            "root_q_se": np.array([[0.01, 0.02], [0.03, np.nan]])}
    voi = value_of_information(info, 1)
    assert voi.visits == (1, 12) and math.isnan(voi.se)
    assert voi.text().endswith("(SE unknown: Q(1,1) rests on n = 1 simulation, and an SE needs at least 2)")
    assert "± 0.032 (SE)" in value_of_information(info, 0).text()  # both edges have an SE: sqrt(.03² + .01²)
    no_se = value_of_information({"root_q": info["root_q"]}, 1)
    assert no_se.text().endswith("(SE unknown: the planner reports no root_q_se)")
    assert VOI(1, 0.06, 0.05).text().endswith("within noise (|z| = 1.2 < 2)")


def test_compare_names_agents_with_label(capsys):
    from arlkit_viewer.compare import agent_labels

    assert agent_labels(["bamcp++:sims=5", "bamcp++:sims=9"], [None, "big"]) == ["bamcp-pp", "big"]
    args = ["compare", "--env", "bandit:trials=6", "--label", "one=first-n:n=1", "--label", "three=first-n:n=3",
            "--agent", "random", "--quiet"]
    assert main(args + ["--json"]) == 0
    agents = json.loads(capsys.readouterr().out)["agents"]
    assert [(a["name"], a["agent"], a["entity"]) for a in agents] == [
        ("one", "first-n:n=1", "agents/one"), ("three", "first-n:n=3", "agents/three"),
        ("random", "random", "agents/random")]
    assert agents[1]["queries"] > agents[0]["queries"]  # each ran its own spec
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "one = first-n:n=1" in out and any(line.startswith("three ") for line in out.splitlines())
    assert main(["compare", "--env", "bandit", "--label", "a=random", "--label", "a=first-n"]) == 2
    assert "the name 'a' is given to two agents" in capsys.readouterr().err


def test_cli_ablation_json_names_the_part_that_moves_most(capsys):
    assert main(["evaluate", "--env", "bandit", "--ablate", "first-n:n=3", "--episodes", "10", "--draws", "24",
                 "--seed", "3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    spec, variant = data["agents"]
    assert (spec["label"], variant["label"], variant["agent"]) == ("first-n:n=3", "query=first-n", "first-n")
    abl = data["ablation"]
    assert abl["preset"] == "first-n" and abl["moves_ratio_most"] == abl["moves_queries_most"] == "query"
    (swap,) = abl["swaps"]
    assert (swap["part"], swap["from"], swap["to"]) == ("query", "first-n (n=3)", "first-n")
    assert swap["ratio_change"] == pytest.approx(variant["ratio"] - spec["ratio"])
    assert swap["queries_change"] == pytest.approx(variant["queries"] - spec["queries"])
    assert main(["evaluate", "--env", "bandit", "--ablate", "first-n:n=3", "--episodes", "10", "--draws", "24",
                 "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert "ablation of first-n:n=3 (preset first-n)" in out
    assert "moves the ratio most: query" in out and "query: first-n (n=3) -> first-n  ratio" in out


def test_a_comparison_does_not_depend_on_the_number_of_workers():
    one = evaluate_agents("bandit", ["first-n:n=1", "random"], episodes=6, draws=5, seed=2)
    two = evaluate_agents("bandit", ["first-n:n=1", "random"], episodes=6, draws=5, seed=2, workers=2)
    for a, b in zip(one.results, two.results):
        assert np.array_equal(a.returns, b.returns) and np.array_equal(a.queries, b.queries)
