"""Section 3.2's pathologies: RL exploration principles that, adapted to ARL, never query.

* :class:`PSRLAgent` (posterior sampling / Thompson sampling): each episode it draws a model
  from its belief and acts optimally in it. A sampled model is treated as known, and an
  optimal agent in a known MDP never pays to observe a reward, so it never queries.
* :class:`OptimisticAgent` (optimism in the face of uncertainty): it acts optimally in an
  optimistic MDP (upper-confidence reward means, posterior-mean transitions), which it
  treats as (temporarily) known, so it never queries either.

Both still update their transition beliefs (next states are always seen), but their reward
beliefs never move: whatever the prior says about the rewards, they keep believing it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from arlkit.agents.base import Agent, Decision
from arlkit.belief import Belief
from arlkit.problem import ARLProblem, TaskSpec
from arlkit.value_iteration import finite_horizon_q

__all__ = ["PlanningAgent", "PSRLAgent", "OptimisticAgent", "plan_q"]


def _clean_rows(probs: np.ndarray) -> np.ndarray:
    sums = probs.sum(axis=-1, keepdims=True)
    bad = ~(np.abs(sums - 1.0) < 1e-9)
    if bad.any():  # an all-underflow Dirichlet draw: fall back to uniform
        probs = np.where(bad, 1.0 / probs.shape[-1], probs / np.where(sums > 0, sums, 1.0))
    return probs


def plan_q(task: TaskSpec, expected_rewards: np.ndarray, transitions: np.ndarray, steps: int,
           owner: str = "planning") -> np.ndarray:
    """``[steps, S, A]`` optimal finite-horizon Q-values of the model ``(expected_rewards [S, A],
    transitions [S, A, S])`` over the next ``steps`` steps (the rest of the episode); no queries."""
    S, A = task.num_states, task.max_actions
    model = ARLProblem(num_actions=task.num_actions, transitions=_clean_rows(transitions),
                       reward_means=np.zeros((S, A)), start_state=task.start_state, episode_length=int(steps),
                       horizon=int(steps), discount=task.discount, query_cost=task.query_cost, name="planning-model")
    return finite_horizon_q(model, owner=owner, expected_rewards=expected_rewards)


class PlanningAgent(Agent):
    """Plans in a model built from its belief at each episode start (and every
    ``replan_every`` steps), acts greedily in it, and never queries."""

    def __init__(self, task: TaskSpec, seed: int, belief: Belief, replan_every: int | None = None):
        self.task = task
        self.belief = belief
        self.rng = np.random.default_rng(seed)
        self.L = int(task.steps_per_episode)
        self.replan_every = int(replan_every) if replan_every else self.L
        self.plan: np.ndarray | None = None
        self.plan_start = 0
        self.plans = 0

    def model(self) -> tuple[np.ndarray, np.ndarray]:
        """``(expected rewards [S, A], transitions [S, A, S])`` to plan in."""
        raise NotImplementedError

    def _ensure_plan(self, t: int):
        if self.plan is not None and t == self.plan_start:
            return
        in_episode = t % self.L
        if self.plan is None or in_episode == 0 or t - self.plan_start >= min(self.replan_every,
                                                                                 self.plan.shape[0]):
            means, probs = self.model()
            steps = min(self.L - in_episode, self.task.horizon - t)
            self.plan = plan_q(self.task, means, probs, steps)
            self.plan_start = t
            self.plans += 1

    def _choose(self, q: np.ndarray, s: int) -> int:
        k = int(self.task.num_actions[s])
        row = q[:k]
        best = np.flatnonzero(row >= row.max() - 1e-12)
        return int(best[0]) if best.size == 1 else int(best[self.rng.integers(best.size)])

    def action_info(self, t: int, state: int) -> tuple[Decision, dict[str, Any]]:
        self._ensure_plan(t)
        q = self.plan[t - self.plan_start, state]
        r = self.belief.rewards
        return Decision(False, self._choose(q, state)), {"q_values": q.copy(), "reward_means": r.mean(),
                                                         "reward_sd": r.sd()}

    def observe(self, t, state, decision, observed_reward, next_state, episode_end):
        self.belief.update(state, decision[1], observed_reward, next_state, episode_end)

    def summary(self) -> dict[str, Any]:
        return {"plans": int(self.plans), **self.belief.rewards.summary()}


class PSRLAgent(PlanningAgent):
    """Posterior sampling: one model drawn from the belief per plan (per episode by default)."""

    def model(self):
        return self.belief.sample_expected_model(self.rng)


class OptimisticAgent(PlanningAgent):
    """Optimism: reward means ``min(1, mean + bonus / sqrt(alpha + beta))`` (a UCB-style bonus
    shrinking with the pseudo-count; known rewards get none), posterior-mean transitions.
    Categorical rewards: ``min(max level, expected + bonus * (max - min level) / sqrt(count))``,
    the same rule on the levels' range."""

    def __init__(self, task, seed, belief, bonus: float, replan_every=None):
        super().__init__(task, seed, belief, replan_every)
        self.bonus = float(bonus)

    def model(self):
        return self.belief.rewards.optimistic_expected(self.bonus), self.belief.transitions.mean()
