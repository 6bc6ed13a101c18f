"""Baseline agents: random, optimal (value iteration on the true MDP), optimal minus k queries."""

from __future__ import annotations

import attrs
import numpy as np

from arlkit.agents.base import Agent, Decision
from arlkit.hookspecs import hookimpl
from arlkit.params import param
from arlkit.registry import component
from arlkit.solvers import finite_horizon_q

__all__ = ["RandomAgent", "RandomConfig", "OptimalAgent", "OptimalConfig", "OptimalMinusQueriesConfig",
    "register_agents"]


class RandomAgent(Agent):
    def __init__(self, task, seed, query_prob):
        self.task = task
        self.rng = np.random.default_rng(seed)
        self.query_prob = query_prob

    def action_info(self, t, state):
        a = int(self.rng.integers(self.task.num_actions[state]))
        q = bool(self.query_prob > 0 and self.rng.random() < self.query_prob)
        return Decision(q, a), {}


@component("agent", "random")
@attrs.frozen
class RandomConfig:
    """Uniformly random actions; queries with probability query_prob (default never)."""

    query_prob: float = param(0.0, "probability of querying each step", ge=0.0, le=1.0)

    def build(self, task, seed, oracle=None):
        return RandomAgent(task, seed, self.query_prob)


class OptimalAgent(Agent):
    """Acts optimally in the true MDP (told by the oracle); queries on its first k steps."""

    def __init__(self, task, oracle, queries, name):
        self.task = task
        self.Q = finite_horizon_q(oracle, owner=name)
        self.queries = queries

    def action_info(self, t, state):
        q = self.Q[t, state]
        a = int(np.argmax(q))
        return Decision(t < self.queries, a), {"q_values": q.copy()}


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
