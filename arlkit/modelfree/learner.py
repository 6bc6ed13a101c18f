"""A tabular epsilon-greedy Q-learner for ARL that learns only from rewards it observed.

The learner keeps ``Q`` as ragged Python lists (``Q[s]`` has ``num_actions[s]`` floats):
one model-free step is a handful of list operations on Python floats, a few microseconds.

What a step teaches it depends on ``unqueried``:

* with a query (or in regular RL, where every reward is seen): the Q-learning update
  ``Q[s][a] += lr * (r + gamma * max Q[s'] - Q[s][a])`` (no bootstrap at an episode's end);
* without a query, ``unqueried="skip"`` (default): nothing at all;
* without a query, ``unqueried="mean"``: the same update with ``r`` replaced by the mean of
  the rewards observed so far for ``(s, a)`` (skipped if it was never queried). This learns
  from the transition it saw, never anything new about the reward.
"""

from __future__ import annotations

import random
from typing import Any

from arlkit.agents.base import Agent, Decision
from arlkit.modelfree.heuristics import QueryHeuristic
from arlkit.problem import TaskSpec

__all__ = ["QLearner", "QLearnerAgent", "optimistic_init_value"]


def optimistic_init_value(task: TaskSpec, discount: float) -> float:
    """The largest return any step can start: ``R_max * min(L, 1 / (1 - gamma))`` where
    ``L`` is the number of steps per episode."""
    r_max = float(task.reward_scale.max())
    steps = float(task.steps_per_episode)
    if discount < 1.0:
        steps = min(steps, 1.0 / (1.0 - discount))
    return r_max * steps


class QLearner:
    """Tabular Q-values plus the per-pair mean of observed rewards."""

    def __init__(self, task: TaskSpec, *, learning_rate: float = 0.5, lr_schedule: str = "constant",
                 discount: float = 0.95, init_value: float = 0.0, unqueried: str = "skip"):
        if lr_schedule not in ("constant", "visits"):
            raise ValueError(f"lr_schedule must be constant or visits, got {lr_schedule!r}")
        if unqueried not in ("skip", "mean"):
            raise ValueError(f"unqueried must be skip or mean, got {unqueried!r}")
        self.num_actions = [int(k) for k in task.num_actions]
        self.actions = [list(range(k)) for k in self.num_actions]
        self.Q = [[float(init_value)] * k for k in self.num_actions]
        self.reward_sum = [[0.0] * k for k in self.num_actions]
        self.reward_count = [[0] * k for k in self.num_actions]
        self.updates = [[0] * k for k in self.num_actions]  # counted for lr_schedule=visits only
        self.lr = float(learning_rate)
        self.visits_schedule = lr_schedule == "visits"
        self.gamma = float(discount)
        self.use_mean = unqueried == "mean"

    def update(self, s: int, a: int, observed_reward: float | None, s_next: int, terminal: bool) -> None:
        """One Q-learning step on a real transition; ``observed_reward=None`` is the null reward."""
        if observed_reward is None:
            if not self.use_mean:
                return
            n = self.reward_count[s][a]
            if n == 0:
                return
            r = self.reward_sum[s][a] / n
        else:
            r = float(observed_reward)
            self.reward_sum[s][a] += r
            self.reward_count[s][a] += 1
        target = r if terminal else r + self.gamma * max(self.Q[s_next])
        row = self.Q[s]
        if self.visits_schedule:
            k = self.updates[s][a] + 1
            self.updates[s][a] = k
            lr = 1.0 / k if 1.0 / k > self.lr else self.lr
        else:
            lr = self.lr
        row[a] += lr * (target - row[a])

    def greedy_value(self, s: int) -> float:
        return max(self.Q[s])

    def q_values(self) -> list[list[float]]:
        return [list(r) for r in self.Q]


class QLearnerAgent(Agent):
    """Epsilon-greedy on a :class:`QLearner`; a :class:`QueryHeuristic` decides the queries.

    Each step: ``heuristic.start_step(t, s)``; then with probability ``epsilon`` (while
    ``heuristic.exploring``) a uniform pick among ``heuristic.explore_actions(s, actions)``
    (greedy if that is empty), else the greedy action with ties broken uniformly at random;
    then ``query = heuristic.query(t, s, a)``. Random draws come from ``random.Random(seed)``.
    """

    def __init__(self, task: TaskSpec, seed: int, learner: QLearner, heuristic: QueryHeuristic,
                 epsilon: float):
        self.task = task
        self.rng = random.Random(int(seed))
        self.learner = learner
        self.heuristic = heuristic
        self.epsilon = float(epsilon)
        self.L = int(task.steps_per_episode)
        self.horizon = int(task.horizon)
        self.explored_steps = 0

    def _greedy(self, s: int) -> int:
        row = self.learner.Q[s]
        k = len(row)
        if k == 1:
            return 0
        best = max(row)
        ties = [a for a in range(k) if row[a] == best]
        return ties[0] if len(ties) == 1 else ties[int(self.rng.random() * len(ties))]

    def _decide(self, t: int, s: int) -> tuple[int, bool, bool]:
        h = self.heuristic
        h.start_step(t, s)
        explored = False
        a = -1
        if h.exploring and self.epsilon > 0.0 and self.rng.random() < self.epsilon:
            cand = h.explore_actions(s, self.learner.actions[s])
            if cand:
                a = cand[int(self.rng.random() * len(cand))]
                explored = True
        if a < 0:
            a = self._greedy(s)
        return a, h.query(t, s, a), explored

    def act(self, t: int, state: int) -> Decision:
        a, q, explored = self._decide(t, state)
        self.explored_steps += explored
        return Decision(q, a)

    def action_info(self, t: int, state: int) -> tuple[Decision, dict[str, Any]]:
        a, q, explored = self._decide(t, state)
        self.explored_steps += explored
        return Decision(q, a), {"q_values": list(self.learner.Q[state]), "explored": explored}

    def observe(self, t, state, decision, observed_reward, next_state, episode_end):
        h = self.heuristic
        h.observe(t, state, decision[1], decision[0])
        if h.learning:
            self.learner.update(state, decision[1], observed_reward, next_state,
                                episode_end or t + 1 >= self.horizon)

    def summary(self) -> dict[str, Any]:
        return {"q_values": self.learner.q_values(), "explored_steps": int(self.explored_steps),
                "query_heuristic": self.heuristic.summary()}
