"""The variance experiment's parts: the safe-risky environment, the query-pairs report kind
(counted by hand), and the experiment file (its smoke budget runs and reports)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from arlkit import make_problem
from arlkit.errors import SpecError
from arlkit.experiments.reports import KINDS
from arlkit.experiments.reports.common import Index, ReportSpec
from arlkit.experiments.reports.query_pairs import pair_counts, section
from arlkit.value_iteration import optimal_expected_return, random_expected_return


def test_safe_risky_ring():
    p = make_problem("safe-risky:risky=0.3;0.6;0.7,safe=0.5,episodes=2")
    assert p.num_states == 3 and p.horizon == 12 and p.categorical
    assert p.reward_levels[0, 0].tolist() == [0.0, 0.5, 1.0]
    np.testing.assert_allclose(p.expected_rewards(), [[0.5, 0.3], [0.5, 0.6], [0.5, 0.7]])
    # Six steps an episode visit every state twice: the best is 0.5 + 0.6 + 0.7 a lap.
    assert optimal_expected_return(p) == pytest.approx(2 * 2 * 1.8)
    assert random_expected_return(p) == pytest.approx(2 * 2 * (0.4 + 0.55 + 0.6))
    with pytest.raises(SpecError, match=r"safe-risky: safe must be a number, > 0.0 and < 1.0, got 1.0"):
        make_problem("safe-risky:safe=1")


def _record(group, agent, queried, states, actions, ret):
    return {"key": f"{group}|{agent}|{ret}", "group": group, "agent": agent, "point": {}, "group_point": {},
            "rep": 0, "return": ret, "queried": queried, "states": states, "actions": actions}


def test_query_pairs_counts_queries_and_visits_per_pair():
    recs = [_record("G", "X", [1, 0, 1, 1], [0, 0, 1, 0], [0, 1, 1, 0], 1.0),
            _record("G", "X", [0, 0, 1, 0], [0, 0, 1, 1], [1, 1, 1, 0], 3.0)]
    assert pair_counts(recs[0]) == ({(0, 0): 2, (1, 1): 1}, {(0, 0): 2, (0, 1): 1, (1, 1): 1})
    spec = ReportSpec(name="t", title="t", reports=("query-pairs",), groups=(("G", {}),), agents=(("X", ()),))
    out = section(Index(spec, recs), spec)
    series = out.data["panels"]["G"]["series"]["X"]
    assert out.data["panels"]["G"]["pairs"] == [[0, 0], [0, 1], [1, 0], [1, 1]]
    assert series["queries"] == [1.0, 0.0, 0.0, 1.0] and series["visits"] == [1.0, 1.5, 0.5, 1.0]
    assert series["return"] == 2.0 and "| X | 2.0[1.4] | 1.00 [1.0] | 0.00 [1.5] | 0.00 [0.5] | 1.00 [1.0] | 2.00 |" \
        in out.markdown
    assert "query-pairs" in KINDS
    # Without per-step arrays the group is named in a note, not silently dropped.
    bare = [{k: v for k, v in r.items() if k not in ("queried", "states", "actions")} for r in recs]
    assert "has no per-step records" in section(Index(spec, bare), spec).notes[0]


def test_the_variance_experiment_runs_at_the_smoke_budget(tmp_path, capsys):
    from arlkit.cli import main

    out = tmp_path / "variance"
    argv = ["reproduce", "variance", "--budget", "smoke", "--agents", "First-N,MCCH,Bayes-optimal,Optimal",
            "--out", str(out), "--quiet", "--no-rerun", "--no-plots"]
    assert main(argv) == 0, capsys.readouterr().err
    report = json.loads((out / "report.json").read_text())
    pairs = report["query-pairs"]["panels"]
    assert set(pairs) == {"Bandit (coin better)", "Bandit (sure better)", "Bandit (two coins)", "Ring"}
    assert len(pairs["Ring"]["pairs"]) <= 6  # the pairs visited in the runs
    # First-N n=1 queries each pair it visits exactly once.
    ring = pairs["Ring"]["series"]["First-N n=1"]
    assert all(q == (1.0 if v > 0 else 0.0) for q, v in zip(ring["queries"], ring["visits"]))
    assert "Bayes-optimal" in (out / "report.md").read_text()
