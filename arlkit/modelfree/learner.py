"""A tabular epsilon-greedy Q-learner for ARL that learns from every step it takes.

The learner keeps its tables as ragged Python lists (``Q[s]`` has ``num_actions[s]`` floats):
one model-free step is a handful of list operations on Python floats, a few microseconds.

What a step teaches it:

* with a query (or in regular RL, where every reward is seen): the reward joins the pair's
  statistics, then the Q-learning update
  ``Q[s][a] += lr * (r + gamma * max Q[s'] - Q[s][a])`` (no bootstrap at an episode's end);
* without a query, ``unqueried="estimate"`` (default): the same update with ``r`` replaced by
  the pair's reward estimate (:meth:`QLearner.reward_estimate`), so values learned at queried
  pairs propagate back through unqueried steps; nothing new is learned about the reward;
* without a query, ``unqueried="skip"``: nothing at all (the Q-values of a pair stop moving
  once it is no longer queried; kept for comparison).

The reward estimate of a pair is, with ``reward_estimate="empirical"`` (default), the mean of
its observed rewards (``None`` if it was never queried: an unqueried step of such a pair makes
no update); with ``"posterior"``, the posterior mean reward under a symmetric
Dirichlet(``reward_prior``) prior over the pair's reward levels, which for Bernoulli rewards
(levels ``0`` and the scale) is a Beta(``reward_prior``, ``reward_prior``) prior on the mean
times the scale (a never-queried pair: the prior mean). If the task reveals the rewards, their
expected values are the estimates. Categorical rewards need nothing else: the estimate is a
mean reward either way.

With ``replay="backward"`` a step's update waits for the end of its episode, and the
episode's updates then run last step first, so a reward reaches the episode's first step in
one episode (in a run of one episode the updates stay online). The constructor's defaults are
the plain rule (constant step size, online updates, initial values 0); the agent configs'
defaults (``plugins/modelfree.py``) are the measured ones.

Besides ``Q`` the learner records what a query heuristic may read (see ``docs/modelfree.md``):
``visits``, ``reward_count``, ``reward_sum``, ``reward_max`` (``[S][A_s]``) and
``next_counts`` (``[S][A_s][S]`` ints, the observed transitions; an episode's last step is
not counted, as the reset replaces its transition).
"""

from __future__ import annotations

import random
from typing import Any


import numpy as np

from arlkit.agents.base import Agent, Decision
from arlkit.errors import ConfigError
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


def _ragged(rows, num_actions) -> list[list[float]]:
    return [[float(v) for v in row[:k]] for row, k in zip(rows, num_actions)]


class QLearner:
    """Tabular Q-values plus per-pair visit, reward and transition statistics.

    Attributes a heuristic may read (all indexed ``[s][a]``, ragged to ``num_actions[s]``):
        Q: the Q-values.
        visits: real steps taken with ``(s, a)``.
        reward_count / reward_sum / reward_max: number, sum and largest of its observed rewards
            (``reward_max`` is 0 until the pair's first observed reward).
        scale: the largest reward the pair can pay (Bernoulli: what a success pays).
        next_counts: ``[S][A_s][S]`` observed transition counts (not an episode's last step).
        known_means: ``[S][A_s]`` Bernoulli reward means the task reveals, or ``None``.
        known_rewards: ``[S][A_s]`` expected rewards the task reveals (either kind), or ``None``.

    Arguments (the plain rule by default): learning_rate [0.5], lr_schedule [constant] or
    visits, discount [0.95], init_value [0.0], unqueried [estimate] or skip,
    reward_estimate [empirical] or posterior, reward_prior [0.5], replay [none] or backward.
    """

    def __init__(self, task: TaskSpec, *, learning_rate: float = 0.5, lr_schedule: str = "constant",
                 discount: float = 0.95, init_value: float = 0.0, unqueried: str = "estimate",
                 reward_estimate: str = "empirical", reward_prior: float = 0.5, replay: str = "none"):
        for name, value, allowed in (("lr_schedule", lr_schedule, ("constant", "visits")),
                                     ("unqueried", unqueried, ("estimate", "skip")),
                                     ("reward_estimate", reward_estimate, ("posterior", "empirical")),
                                     ("replay", replay, ("none", "backward"))):
            if value not in allowed:
                raise ConfigError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")
        if not reward_prior > 0.0:
            raise ConfigError(f"reward_prior must be > 0, got {reward_prior!r}")
        self.num_actions = [int(k) for k in task.num_actions]
        self.actions = [list(range(k)) for k in self.num_actions]
        self.Q = [[float(init_value)] * k for k in self.num_actions]
        self.visits = [[0] * k for k in self.num_actions]
        self.reward_sum = [[0.0] * k for k in self.num_actions]
        self.reward_count = [[0] * k for k in self.num_actions]
        self.reward_max = [[0.0] * k for k in self.num_actions]
        self.scale = _ragged(task.reward_scale, self.num_actions)
        self.known_means = (None if task.known_reward_means is None
                            else _ragged(task.known_reward_means, self.num_actions))
        known = task.known_expected_rewards()
        self.known_rewards = None if known is None else _ragged(known, self.num_actions)
        # The symmetric Dirichlet prior's terms: the sum of each pair's levels and their number.
        self.level_sum = _ragged(np.asarray(task.reward_levels).sum(axis=-1), self.num_actions)
        self.num_levels = float(np.asarray(task.reward_levels).shape[-1])
        S = int(task.num_states)
        self.next_counts = [[[0] * S for _ in range(k)] for k in self.num_actions]
        self.updates = [[0] * k for k in self.num_actions]  # counted for lr_schedule=visits only
        self.lr = float(learning_rate)
        self.visits_schedule = lr_schedule == "visits"
        self.gamma = float(discount)
        self.learn_unqueried = unqueried == "estimate"
        self.empirical = reward_estimate == "empirical"
        self.prior = float(reward_prior)
        # Deferring an episode's updates to its end only pays if another episode follows.
        self.replay = replay == "backward" and task.num_episodes >= 2
        self.episode: list[tuple[int, int, float | None, int, bool]] = []

    def reward_estimate(self, s: int, a: int) -> float | None:
        """The expected reward of ``(s, a)`` given its observed rewards (see the module doc);
        ``None`` only for a never-queried pair under ``reward_estimate="empirical"``."""
        if self.known_rewards is not None:
            return self.known_rewards[s][a]
        n = self.reward_count[s][a]
        if self.empirical:
            return self.reward_sum[s][a] / n if n else None
        # Dirichlet(prior) over the K levels: (sum of rewards + prior * sum of levels) / (n + K
        # prior); with Bernoulli's levels (0, scale), Beta(prior, prior) on the mean, times scale.
        return (self.reward_sum[s][a] + self.prior * self.level_sum[s][a]) / (n + self.num_levels * self.prior)

    def observe(self, s: int, a: int, observed_reward: float | None, s_next: int, terminal: bool,
                learn: bool = True) -> None:
        """Record one real step; with ``learn``, also make its Q-learning update.
        ``observed_reward=None`` is the null reward (no query); ``terminal`` ends an episode."""
        self.visits[s][a] += 1
        if observed_reward is not None:
            r = float(observed_reward)
            self.reward_sum[s][a] += r
            self.reward_count[s][a] += 1
            if r > self.reward_max[s][a] or self.reward_count[s][a] == 1:  # a first reward may be negative
                self.reward_max[s][a] = r
        if not terminal:
            self.next_counts[s][a][s_next] += 1
        if learn:
            if not self.replay:
                self._learn(s, a, observed_reward, s_next, terminal)
                return
            self.episode.append((s, a, observed_reward, s_next, terminal))
        if terminal and self.episode:  # a step is learned iff learning was on when it was taken
            for step in reversed(self.episode):
                self._learn(*step)
            self.episode.clear()

    def _learn(self, s: int, a: int, r: float | None, s_next: int, terminal: bool) -> None:
        if r is None:
            if not self.learn_unqueried:
                return
            r = self.reward_estimate(s, a)
            if r is None:
                return
        target = r if terminal else r + self.gamma * max(self.Q[s_next])
        row = self.Q[s]
        if self.visits_schedule:
            k = self.updates[s][a] + 1
            self.updates[s][a] = k
            lr = 1.0 / k if 1.0 / k > self.lr else self.lr
        else:
            lr = self.lr
        row[a] += lr * (target - row[a])

    def update(self, s: int, a: int, observed_reward: float | None, s_next: int, terminal: bool) -> None:
        """``observe(..., learn=True)``: record the step and make its Q-learning update."""
        self.observe(s, a, observed_reward, s_next, terminal, True)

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
    After the step the learner records it, and updates its Q-values while
    ``heuristic.learning``.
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
        self.learner.observe(state, decision[1], observed_reward, next_state,
                             episode_end or t + 1 >= self.horizon, h.learning)

    def summary(self) -> dict[str, Any]:
        return {"q_values": self.learner.q_values(), "explored_steps": int(self.explored_steps),
                "query_heuristic": self.heuristic.summary()}
