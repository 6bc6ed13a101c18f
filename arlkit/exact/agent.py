"""The ``bayes-optimal`` agent: acts by the exact solution, keeps its belief as counts (its
config, the registered component, is :mod:`arlkit_plugins.exact`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from arlkit.agents.base import Agent, Decision
from arlkit.exact.solver import BayesSolution

__all__ = ["BayesOptimalAgent"]


class BayesOptimalAgent(Agent):
    """Acts by the exact solution. Its belief is the counts of its own observations.

    ``action_info(t, state)`` returns the decision and its evidence: ``q_exact`` ``[2, A]``
    (the exact Q of every (query, action) at the current belief; NaN for unavailable
    actions and, in regular RL, the no-query row), the same under ``root_q`` for tools that
    plot a planner's root Q, ``value`` (V* at the belief), ``reward_means`` and ``reward_sd``
    ``[S, A]`` (the posterior), ``counts`` ``[d]`` (per counted pair its count of each level:
    successes, failures for Beta-Bernoulli rewards),
    ``belief_states`` and ``prior_value``.
    """

    def __init__(self, task, solution: BayesSolution, belief):
        self.task = task
        self.solution = solution
        self.belief = belief
        model = solution.model
        self._slot = model.kernel.pair_slot
        self._levels = model.levels  # [S, A, K] in the kernel's order
        self._K = model.num_levels
        self.counts = np.zeros(model.num_counts, dtype=np.int64)
        self._prior_index = {pair: u for u, pair in enumerate(model.prior_pairs)}
        self._prior_counts = np.zeros((len(model.prior_pairs), self._K))

    def _prior_pairs_correction(self, t: int, state: int) -> float:
        """What the dropped pairs' own observations add to every Q at this belief.

        A decision-irrelevant pair earns its posterior mean on every future visit whatever
        the policy, so its observations shift all Q-values equally; the solution priced it at
        the prior mean. Non-zero only when such a pair was observed (regular RL)."""
        model = self.solution.model
        if not model.prior_pairs or not self._prior_counts.any():
            return 0.0
        a, n = model.prior_counts, self._prior_counts
        posterior = (a + n) / (a + n).sum(axis=1, keepdims=True)
        prior = a / a.sum(axis=1, keepdims=True)
        shift = ((posterior - prior) * model.prior_levels).sum(axis=1)
        return float(shift @ model.prior_visits[t, state])

    def action_info(self, t: int, state: int) -> tuple[Decision, dict[str, Any]]:
        i, a, value, q = self.solution.decision(t, state, self.counts)
        shift = self._prior_pairs_correction(t, state)
        if shift:
            q = q + shift
            value += shift
        decision = Decision(bool(i) and not self.task.regular_rl, a)
        info = {"q_exact": q, "root_q": q.copy(), "value": value, "reward_means": self.belief.rewards.mean(),
                "reward_sd": self.belief.rewards.sd(),
                "counts": self.counts.copy(), "belief_states": self.solution.num_states,
                "prior_value": self.solution.prior_value}
        return decision, info

    def observe(self, t, state, decision, observed_reward, next_state, episode_end):
        self.belief.update(state, decision.action, observed_reward, next_state, episode_end)
        if observed_reward is None:
            return
        hits = np.flatnonzero(self._levels[state, decision.action] == observed_reward)
        if hits.size == 0:  # a pair without counts (its levels are all equal, or known)
            return
        outcome = int(hits[0])
        j = int(self._slot[state, decision.action])
        if j >= 0:
            self.counts[self._K * j + outcome] += 1
        elif (state, decision.action) in self._prior_index:
            self._prior_counts[self._prior_index[(state, decision.action)], outcome] += 1

    def summary(self):
        return {"belief_states": self.solution.num_states, "prior_value": self.solution.prior_value}
