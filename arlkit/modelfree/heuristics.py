"""Query heuristics: when a model-free learner pays to see a reward.

A heuristic is built once per run, from its config, with ``config.build(task, learner)``, and
then asked plain-Python questions each step (no hook calls in the loop):

* :meth:`QueryHeuristic.start_step` ``(t, s)``: called first, before the action is chosen
  (MCCH decides here whether it stops, so that the stop step itself is already greedy);
* :meth:`QueryHeuristic.query` ``(t, s, a) -> bool``: query the reward of this step?
* :meth:`QueryHeuristic.explore_actions` ``(s, actions) -> list``: the actions an
  exploratory (epsilon) pick may choose in ``s``; an empty list means "act greedily".
* :meth:`QueryHeuristic.observe` ``(t, s, a, queried)``: bookkeeping after the step.
* ``exploring`` / ``learning``: whether the learner still explores (epsilon) and still
  updates its Q-values; MCCH switches both off when it stops querying.

The built-in heuristics (``always``, ``never``, ``first-n``, ``mcch``) are registered as
``query-heuristic`` components by the ``modelfree`` plugin (``arlkit_plugins.modelfree``).
"""

from __future__ import annotations

from typing import Any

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
    """Mind-Changing Cost Heuristic (Krueger et al. 2016, adapted to MDPs as in the paper).

    Queries while ``c * mu < E * (Q_max - V_t)``:

    * ``E`` = episodes left, counting the current one's unfinished fraction:
      ``(horizon - t) / steps_per_episode`` (so a single long episode still shrinks);
    * ``Q_max`` = ``task.max_episode_return()``, the largest reward scale on every step;
    * ``V_t`` = the learner's greedy value at the start state, ``max_a Q(start, a)``,
      clipped to ``[0, Q_max]``.

    The first step at which the condition fails is the stop step: from then on it never
    queries again, and the learner stops exploring and stops updating (it exploits its fixed
    Q-values greedily).

    Because ``E * Q_max = (horizon - t) * R_max``, while ``V_t`` is still near 0 MCCH queries
    roughly every step ``t < horizon - c * mu / R_max``: ``mu`` sets how many steps before the
    end it gives up, which is why it must be tuned per task (as the paper did).
    """

    name = "mcch"

    def __init__(self, task: TaskSpec, learner, mu: float):
        self.mu = float(mu)
        self.cost = float(task.query_cost)
        self.q_max = float(task.max_episode_return())
        self.horizon = int(task.horizon)
        self.steps_per_episode = int(task.steps_per_episode)
        self.start_row = learner.Q[int(task.start_state)]  # a live reference to the learner's row
        self.stop_step: int | None = None
        self.stop_value: float | None = None

    def value(self) -> float:
        v = max(self.start_row)
        return 0.0 if v < 0.0 else (self.q_max if v > self.q_max else v)

    def bound(self, t: int) -> float:
        """``E * (Q_max - V_t)``, the approximate bound on the value of querying at ``t``."""
        return (self.horizon - t) / self.steps_per_episode * (self.q_max - self.value())

    def start_step(self, t, s):
        if self.stop_step is not None:
            return
        v = max(self.start_row)  # value() and bound(t), inlined: this runs every step
        v = 0.0 if v < 0.0 else (self.q_max if v > self.q_max else v)
        if not self.cost * self.mu < (self.horizon - t) / self.steps_per_episode * (self.q_max - v):
            self.stop_step = int(t)
            self.stop_value = self.value()
            self.exploring = False
            self.learning = False

    def query(self, t, s, a):
        return self.stop_step is None

    def summary(self):
        stop = self.stop_step
        return {"name": self.name, "mu": self.mu, "q_max": self.q_max, "stopped": stop is not None,
                "stop_step": stop,
                "stop_episode": None if stop is None else stop // self.steps_per_episode,
                "stop_value": self.stop_value}
