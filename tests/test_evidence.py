"""Evidence only when asked (issue 23): a run builds the planner's evidence dict (``action_info``,
which copies q_m and the posterior every step) only for an observer that reads it."""

from __future__ import annotations

import numpy as np

from arlkit import Observer, make_agent_config, make_problem, run
from arlkit.cli.run import SearchLimits
from arlkit.search.planner import SearchPlanner


class _Evidence(Observer):
    """Wants the evidence (the default): records the steps whose search stopped early."""

    def __init__(self):
        self.stopped: list[int] = []

    def on_decision(self, t, state, decision, info):
        if info["stopped_early"]:
            self.stopped.append(int(t))


def test_a_run_builds_the_evidence_only_for_an_observer_that_wants_it(monkeypatch):
    problem = make_problem("bandit", episodes=6)
    # 40 nodes stop the early, deep searches; the last steps' trees are smaller than that.
    config = make_agent_config("bamcp:sims=300,max_nodes=40")
    asked: list[int] = []
    real = SearchPlanner.action_info

    def counting(self, t, state):
        asked.append(int(t))
        return real(self, t, state)

    monkeypatch.setattr(SearchPlanner, "action_info", counting)
    limits = SearchLimits()
    quiet = run(problem, config, seed=2, observers=[limits])
    assert asked == []  # SearchLimits reads the planner's flag: no evidence was built

    evidence, limits_too = _Evidence(), SearchLimits()
    loud = run(problem, config, seed=2, observers=[evidence, limits_too])
    assert asked == list(range(problem.horizon))

    plain = run(problem, config, seed=2)
    for other in (loud, plain):  # the same decisions and outcomes on every path
        for field in ("actions", "queried", "rewards", "states"):
            np.testing.assert_array_equal(getattr(quiet, field), getattr(other, field))
        assert other.total_return == quiet.total_return
    assert limits.stopped_steps == evidence.stopped == limits_too.stopped_steps
    assert 0 < len(limits.stopped_steps) < problem.horizon, limits.stopped_steps
