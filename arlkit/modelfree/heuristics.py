"""Query heuristics: when a model-free learner pays to see a reward.

A heuristic is built once per run, from its config, with ``config.build(task, learner, rng)``
(``rng``: a ``numpy.random.Generator`` seeded by the run, independent of the learner's own
draws; a config whose ``build`` takes only ``(task, learner)`` still works), and then asked
plain-Python questions each step (no hook calls in the loop):

* :meth:`QueryHeuristic.start_step` ``(t, s)``: called first, before the action is chosen
  (MCCH decides here, at the start of each episode, whether the episode queries);
* :meth:`QueryHeuristic.query` ``(t, s, a) -> bool``: query the reward of this step?
* :meth:`QueryHeuristic.explore_actions` ``(s, actions) -> list``: the actions an
  exploratory (epsilon) pick may choose in ``s``; an empty list means "act greedily".
* :meth:`QueryHeuristic.observe` ``(t, s, a, queried)``: bookkeeping after the step.
* ``exploring`` / ``learning``: whether the learner still explores (epsilon) and still
  updates its Q-values; MCCH switches both off when it stops querying.

A heuristic may read the learner it was built with (:class:`~arlkit.modelfree.QLearner`:
``Q``, ``visits``, ``reward_count``, ``reward_sum``, ``reward_max``, ``next_counts``,
``reward_estimate(s, a)``); see ``docs/modelfree.md`` for the interface and an example.

The built-in heuristics (``always``, ``never``, ``first-n``, ``mcch``) are registered as
``query-heuristic`` components by the ``modelfree`` plugin (``arlkit_plugins.modelfree``).
"""

from __future__ import annotations

from typing import Any

from arlkit.errors import ConfigError
from arlkit.modelfree.episode_values import evidence_arrays, greedy_value, optimistic_value
from arlkit.problem import TaskSpec

__all__ = ["QueryHeuristic", "AlwaysQuery", "NeverQuery", "FirstN", "MCCH"]


class QueryHeuristic:
    """Base class: never queries, never restricts exploration."""

    name = "heuristic"
    exploring = True
    learning = True

    def start_step(self, t: int, s: int) -> None:
        pass

    def query(self, t: int, s: int, a: int) -> bool:
        return False

    def explore_actions(self, s: int, actions: list[int]) -> list[int]:
        return actions

    def observe(self, t: int, s: int, a: int, queried: bool) -> None:
        pass

    def summary(self) -> dict[str, Any]:
        return {"name": self.name}


class AlwaysQuery(QueryHeuristic):
    """Query every step: plain RL that pays ``c`` per step."""

    name = "always"

    def query(self, t, s, a):
        return True


class NeverQuery(QueryHeuristic):
    """Never query: a TD learner that can learn nothing about rewards (Section 3.2)."""

    name = "never"


class FirstN(QueryHeuristic):
    """Query ``(s, a)`` on its first ``n`` visits; a pair queried ``n`` times is never an
    exploratory pick (it is still taken when it is the greedy action, unqueried)."""

    name = "first-n"

    def __init__(self, task: TaskSpec, n: int):
        self.n = int(n)
        self.counts = [[0] * int(k) for k in task.num_actions]

    def query(self, t, s, a):
        return self.counts[s][a] < self.n

    def explore_actions(self, s, actions):
        row = self.counts[s]
        n = self.n
        return [a for a in actions if row[a] < n]

    def observe(self, t, s, a, queried):
        if queried:
            self.counts[s][a] += 1

    def summary(self):
        return {"name": self.name, "n": self.n, "query_counts": [list(r) for r in self.counts]}


class MCCH(QueryHeuristic):
    """Mind-Changing Cost Heuristic (Krueger et al. 2016), adapted to MDPs as in the paper.

    At the start of each decision period (an episode, on a task of two or more episodes) it
    decides whether the whole period queries: it does while ``c * mu < E * (Q_max - V_t)``:

    * ``E``: whole periods left, the current one included;
    * ``Q_max``: the best one-period return consistent with the evidence, from the state where
      the period starts (:func:`~arlkit.modelfree.episode_values.optimistic_value`);
    * ``V_t``: the expected one-period return of the learner's greedy policy with the rewards
      observed so far (:func:`~arlkit.modelfree.episode_values.greedy_value`).

    The first period for which the condition fails is the stop: from then on it never queries,
    and the learner stops exploring and stops updating (it exploits its fixed Q-values). So it
    never stops inside an episode after paying for the episode's first steps.

    In a run of one episode (a 100-step random MDP) whole episodes cannot count down, so the
    episode is cut into decision periods of ``period`` steps (``None``: ``ceil(horizon / 20)``,
    twenty decisions), ``E`` counts the periods left and ``Q_max``, ``V_t`` are one period's
    values from the state it starts in (ours: the paper does not say). ``period`` may only be
    given for a one-episode run: with more episodes MCCH decides at every episode start.

    At the stop, a pair the learner never took has its Q-value (its initial value, optimistic
    by default) set to 0, so that the exploitation follows what was learned; ``V_t`` is the
    value of that exploiting policy.
    """

    name = "mcch"

    def __init__(self, task: TaskSpec, learner, mu: float, period: int | None = None):
        self.task = task
        self.learner = learner
        self.mu = float(mu)
        self.cost = float(task.query_cost)
        self.horizon = int(task.horizon)
        self.steps_per_episode = int(task.steps_per_episode)
        if task.num_episodes >= 2:
            if period is not None:
                raise ConfigError(f"mcch: period applies to a run of one episode; this run has "
                                  f"{task.num_episodes} episodes of {self.steps_per_episode} steps and MCCH "
                                  f"decides at the start of each (leave period out)")
            period = self.steps_per_episode
        elif period is None:
            period = -(-self.horizon // 20)
        self.period = int(period)
        self.next_decision = 0
        self.stop_step: int | None = None
        self.decisions = 0
        self.last_decision: dict[str, float] = {}

    def bound(self, t: int, s: int) -> tuple[float, float, float]:
        """``(E, Q_max, V_t)`` for a period starting at step ``t`` in state ``s``."""
        left = self.horizon - t
        steps = min(self.period, left)
        episodes = -(-left // self.period)
        ev = evidence_arrays(self.learner)
        q_max = optimistic_value(self.task, self.learner, s, steps, ev)
        v_t = greedy_value(self.task, self.learner, s, steps, ev)
        return float(episodes), q_max, v_t

    def start_step(self, t, s):
        if self.stop_step is not None or t < self.next_decision:
            return
        self.next_decision = t + self.period
        episodes, q_max, v_t = self.bound(t, s)
        value = episodes * (q_max - v_t)
        self.decisions += 1
        self.last_decision = {"t": int(t), "E": episodes, "q_max": q_max, "v": v_t, "bound": value}
        if not self.cost * self.mu < value:
            self.stop_step = int(t)
            self.exploring = False
            self.learning = False
            # Exploit what was learned: a pair never taken has no value yet, only its
            # initial one (optimistic by default), which would otherwise win every tie.
            learner = self.learner
            for q_row, v_row in zip(learner.Q, learner.visits):
                for a, n in enumerate(v_row):
                    if n == 0:
                        q_row[a] = 0.0

    def query(self, t, s, a):
        return self.stop_step is None

    def summary(self):
        stop = self.stop_step
        return {"name": self.name, "mu": self.mu, "period": self.period, "stopped": stop is not None,
                "stop_step": stop, "stop_episode": None if stop is None else stop // self.steps_per_episode,
                "decisions": self.decisions, "last_decision": dict(self.last_decision)}
