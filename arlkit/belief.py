"""Belief models: conjugate posteriors over the unknown rewards and transitions.

A belief is flat arrays, so that compiled search kernels can sample from it:

* :class:`RewardBelief`: Beta-Bernoulli per (s, a): ``alpha``, ``beta`` ``[S, A]``; pairs
  with ``known[s, a]`` use ``known_mean[s, a]`` instead (a point mass).
* :class:`TransitionBelief`: Dirichlet-categorical per (s, a): ``counts`` ``[S, A, S]``
  (prior pseudo-counts plus observed counts); rows with ``known[s, a]`` use
  ``known_probs[s, a]``.

Updates follow the ARL rule: the transition ``(s, a, s')`` is always seen (except at an
episode's end, where the reset replaces it); the reward only when it was observed.
"""

from __future__ import annotations

import attrs
import numpy as np

from arlkit.errors import ConfigError
from arlkit.problem import TaskSpec

__all__ = ["RewardBelief", "TransitionBelief", "Belief"]


@attrs.define(eq=False)
class RewardBelief:
    """Beta posterior over each Bernoulli reward mean. Arrays ``[S, A]``."""

    alpha: np.ndarray
    beta: np.ndarray
    known: np.ndarray
    known_mean: np.ndarray
    scale: np.ndarray

    @classmethod
    def beta_bernoulli(cls, task: TaskSpec, alpha=0.5, beta=0.5) -> "RewardBelief":
        shape = (task.num_states, task.max_actions)
        a = np.broadcast_to(np.asarray(alpha, dtype=np.float64), shape).copy()
        b = np.broadcast_to(np.asarray(beta, dtype=np.float64), shape).copy()
        if a.min() <= 0 or b.min() <= 0:
            raise ConfigError("beta-bernoulli: reward_alpha and reward_beta must be > 0")
        return cls(a, b, np.zeros(shape, dtype=np.bool_), np.zeros(shape), task.reward_scale.copy())

    @classmethod
    def known_rewards(cls, task: TaskSpec) -> "RewardBelief":
        if task.known_reward_means is None:
            raise ConfigError(f"known-rewards: environment {task.name!r} does not reveal its rewards")
        shape = (task.num_states, task.max_actions)
        return cls(np.ones(shape), np.ones(shape), np.ones(shape, dtype=np.bool_),
                   task.known_reward_means.copy(), task.reward_scale.copy())

    def update(self, s: int, a: int, observed_reward: float | None):
        if observed_reward is None or self.known[s, a] or self.scale[s, a] <= 0:
            return
        if observed_reward > 0:
            self.alpha[s, a] += 1.0
        else:
            self.beta[s, a] += 1.0

    def mean(self) -> np.ndarray:
        """``[S, A]`` posterior mean of each Bernoulli parameter."""
        return np.where(self.known, self.known_mean, self.alpha / (self.alpha + self.beta))

    def copy(self) -> "RewardBelief":
        return RewardBelief(*(x.copy() for x in attrs.astuple(self, recurse=False)))


@attrs.define(eq=False)
class TransitionBelief:
    """Dirichlet posterior over each transition row. ``counts`` ``[S, A, S]``."""

    counts: np.ndarray
    known: np.ndarray
    known_probs: np.ndarray

    @classmethod
    def dirichlet(cls, task: TaskSpec, alpha=0.5) -> "TransitionBelief":
        """Symmetric (scalar ``alpha``) or per-row (``[S, A, S]`` array) Dirichlet prior."""
        S, A = task.num_states, task.max_actions
        counts = np.broadcast_to(np.asarray(alpha, dtype=np.float64), (S, A, S)).copy()
        if counts.min() <= 0:
            raise ConfigError("dirichlet: transition_alpha must be > 0")
        return cls(counts, np.zeros((S, A), dtype=np.bool_), np.full((S, A, S), 1.0 / S))

    @classmethod
    def known_transitions(cls, task: TaskSpec) -> "TransitionBelief":
        if task.known_transitions is None:
            raise ConfigError(f"known-transitions: environment {task.name!r} does not reveal its transitions")
        S, A = task.num_states, task.max_actions
        return cls(np.ones((S, A, S)), np.ones((S, A), dtype=np.bool_), task.known_transitions.copy())

    def update(self, s: int, a: int, s_next: int):
        if not self.known[s, a]:
            self.counts[s, a, s_next] += 1.0

    def mean(self) -> np.ndarray:
        """``[S, A, S]`` posterior mean transition probabilities."""
        est = self.counts / self.counts.sum(axis=-1, keepdims=True)
        return np.where(self.known[..., None], self.known_probs, est)

    def copy(self) -> "TransitionBelief":
        return TransitionBelief(self.counts.copy(), self.known.copy(), self.known_probs.copy())


@attrs.define(eq=False)
class Belief:
    """The agent's belief about the unknown parts of the problem, kept apart from the true
    environment (the agent never sees the :class:`~arlkit.ARLProblem`)."""

    rewards: RewardBelief
    transitions: TransitionBelief

    def update(self, s: int, a: int, observed_reward: float | None, s_next: int, episode_end: bool):
        """Bayes update on one real step. ``observed_reward=None`` is the null reward."""
        self.rewards.update(s, a, observed_reward)
        if not episode_end:
            self.transitions.update(s, a, s_next)

    def sample_model(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A full model ``(reward_means [S, A], transitions [S, A, S])`` from the posterior."""
        r = self.rewards
        means = np.where(r.known, r.known_mean, rng.beta(r.alpha, r.beta))
        t = self.transitions
        g = rng.gamma(t.counts)
        total = g.sum(axis=-1, keepdims=True)
        # A row whose gamma draws all underflowed (tiny pseudo-counts) puts all its mass on
        # its largest count, as the lazy sampler does (not a row of zeros).
        fallback = np.arange(g.shape[-1]) == t.counts.argmax(axis=-1)[..., None]
        rows = np.where(total > 0, g / np.where(total > 0, total, 1.0), fallback)
        probs = np.where(t.known[..., None], t.known_probs, rows)
        return means, probs

    def copy(self) -> "Belief":
        return Belief(self.rewards.copy(), self.transitions.copy())
