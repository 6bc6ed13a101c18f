"""The ``bayes-optimal`` agent: acts by the exact solution, keeps its belief as counts."""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np

from arlkit.agents.base import Agent, BeliefAgentConfig, Decision, build_belief
from arlkit.exact.solver import BayesSolution, solve_cached
from arlkit.params import param

__all__ = ["BayesOptimalConfig", "BayesOptimalAgent"]


@attrs.frozen
class BayesOptimalConfig(BeliefAgentConfig):
    """The exact Bayes-optimal ARL policy, by backward induction over belief states.

    For k-armed bandits and tabular MDPs with known transitions and Beta-Bernoulli,
    categorical (Dirichlet over reward levels) or known rewards, in ARL or regular RL. The problem is solved once per process and
    prior (then cached); a problem whose belief-state bound exceeds ``max_states`` is refused.

    Fields (spec keys), with defaults:
        max_states: the budget of belief states (5,000,000; 16 bytes each).
        reduce: the exact reductions, exchangeable pairs and decision-irrelevant pairs
            (true; false keeps every count, for checking).
    Parts: the belief ``rewards`` (auto: beta-bernoulli with reward_alpha, reward_beta,
    categorical with reward_prior for categorical rewards, or known-rewards) and
    ``transitions`` (auto; they must be known).
    """

    max_states: int = param(5_000_000, "budget of belief states; a larger problem is refused", ge=1,
                            le=1_000_000_000)
    reduce: bool = param(True, "exact state reductions: exchangeable pairs, decision-irrelevant pairs")
    parts: dict | None = attrs.field(default=None, repr=False, eq=False)

    def build(self, task, seed, oracle=None):
        from arlkit.registry import get_registry

        belief = build_belief(get_registry(), self, task)
        solution = solve_cached(task, belief.rewards, belief.transitions, reduce=self.reduce,
                                max_states=self.max_states)
        return BayesOptimalAgent(task, solution, belief)

    def solution(self, task) -> BayesSolution:
        """The (cached) exact solution of ``task`` under this config's prior."""
        from arlkit.registry import get_registry

        belief = build_belief(get_registry(), self, task)
        return solve_cached(task, belief.rewards, belief.transitions, reduce=self.reduce, max_states=self.max_states)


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
