"""The baseline agents the ``baselines`` plugin registers: uniformly random actions, and the
optimal policy of the true MDP (an oracle) that may also pay for its first k queries."""

from __future__ import annotations

import numpy as np

from arlkit.agents.base import Agent, Decision
from arlkit.value_iteration import finite_horizon_q

__all__ = ["RandomAgent", "OptimalAgent"]


class RandomAgent(Agent):
    def __init__(self, task, seed, query_prob):
        self.task = task
        self.rng = np.random.default_rng(seed)
        self.query_prob = query_prob

    def action_info(self, t, state):
        a = int(self.rng.integers(self.task.num_actions[state]))
        q = bool(self.query_prob > 0 and self.rng.random() < self.query_prob)
        return Decision(q, a), {}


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
