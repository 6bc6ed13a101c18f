"""Baseline agents: random, optimal (value iteration on the true MDP), optimal minus k queries
(the agents themselves are :mod:`arlkit.agents.baselines`)."""

from __future__ import annotations

import attrs

from arlkit.agents.baselines import OptimalAgent, RandomAgent
from arlkit.hookspecs import hookimpl
from arlkit.params import param
from arlkit.registry import component

__all__ = ["RandomConfig", "OptimalConfig", "OptimalMinusQueriesConfig", "register_agents"]


@component("agent", "random")
@attrs.frozen
class RandomConfig:
    """Uniformly random actions; queries with probability query_prob (default never)."""

    query_prob: float = param(0.0, "probability of querying each step", ge=0.0, le=1.0)

    def build(self, task, seed, oracle=None):
        return RandomAgent(task, seed, self.query_prob)


@component("agent", "optimal")
@attrs.frozen
class OptimalConfig:
    """Optimal policy of the true MDP by value iteration (an oracle; never queries)."""

    needs_oracle = True

    def build(self, task, seed, oracle=None):
        return OptimalAgent(task, oracle, 0, self.component_name)


@component("agent", "optimal-minus-queries")
@attrs.frozen
class OptimalMinusQueriesConfig:
    """The optimal policy that also pays for k queries (its first k steps): the paper's
    fairer comparison line."""

    needs_oracle = True
    k: int = param(3, "number of queries paid for", ge=0)

    def build(self, task, seed, oracle=None):
        return OptimalAgent(task, oracle, self.k, self.component_name)


@hookimpl
def register_agents(register):
    for cls in (RandomConfig, OptimalConfig, OptimalMinusQueriesConfig):
        register(cls)
