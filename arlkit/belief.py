"""Belief models: conjugate posteriors over the unknown rewards and transitions.

A belief is flat arrays, so that compiled search kernels can sample from it:

* :class:`RewardBelief`: Beta-Bernoulli per (s, a): ``alpha``, ``beta`` ``[S, A]``; pairs
  with ``known[s, a]`` use ``known_mean[s, a]`` instead (a point mass).
* :class:`CategoricalRewardBelief`: Dirichlet over each pair's reward levels: ``levels``,
  ``counts`` ``[S, A, K]`` (prior concentrations plus observed counts per level); pairs with
  ``known[s, a]`` use ``known_probs[s, a]``. Beta-Bernoulli is its two-level case: levels
  ``(0, scale)``, counts ``(beta, alpha)``.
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

__all__ = ["RewardBelief", "CategoricalRewardBelief", "TransitionBelief", "Belief"]


def _dirichlet_rows(rng: np.random.Generator, counts: np.ndarray) -> np.ndarray:
    """One Dirichlet draw per row of ``counts`` ``[..., K]`` (normalised gamma draws). A row
    whose draws all underflowed (tiny pseudo-counts) puts all its mass on its largest count."""
    g = rng.gamma(counts)
    total = g.sum(axis=-1, keepdims=True)
    fallback = np.arange(g.shape[-1]) == counts.argmax(axis=-1)[..., None]
    return np.where(total > 0, g / np.where(total > 0, total, 1.0), fallback)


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

    def sd(self) -> np.ndarray:
        """``[S, A]`` posterior standard deviation of each Bernoulli parameter; 0 where the
        reward is known or its scale is 0 (nothing about it is uncertain)."""
        a, b = self.alpha, self.beta
        sd = np.sqrt(a * b / ((a + b) ** 2 * (a + b + 1.0)))
        return np.where(self.known | (self.scale <= 0), 0.0, sd)

    # --- the interface both reward beliefs share ---------------------------------------------
    @property
    def levels(self) -> np.ndarray:
        """``[S, A, 2]`` the reward levels ``(0, scale)``."""
        return np.stack([np.zeros_like(self.scale), self.scale], axis=-1)

    def expected(self) -> np.ndarray:
        """``[S, A]`` the posterior expected reward of each pair."""
        return self.scale * self.mean()

    def sample_expected(self, rng: np.random.Generator) -> np.ndarray:
        """``[S, A]`` the expected rewards of one model drawn from the posterior."""
        return self.scale * np.where(self.known, self.known_mean, rng.beta(self.alpha, self.beta))

    def optimistic_expected(self, bonus: float) -> np.ndarray:
        """``[S, A]`` upper-confidence expected rewards: ``scale * min(1, mean + bonus /
        sqrt(alpha + beta))``; known pairs get no bonus."""
        ucb = np.minimum(1.0, self.mean() + bonus / np.sqrt(self.alpha + self.beta))
        return self.scale * np.where(self.known, self.known_mean, ucb)

    def summary(self) -> dict:
        return {"reward_alpha": self.alpha.tolist(), "reward_beta": self.beta.tolist(),
                "reward_posterior_mean": self.mean().tolist()}

    def copy(self) -> "RewardBelief":
        return RewardBelief(*(x.copy() for x in attrs.astuple(self, recurse=False)))


@attrs.define(eq=False)
class CategoricalRewardBelief:
    """Dirichlet posterior over each pair's reward-level probabilities.

    Arrays: ``levels`` ``[S, A, K]`` (the values, from the task), ``counts`` ``[S, A, K]``
    (concentrations: prior plus observed), ``known`` ``[S, A]`` (bool: the pair's
    probabilities are ``known_probs[s, a]``), ``known_probs`` ``[S, A, K]``.
    """

    levels: np.ndarray
    counts: np.ndarray
    known: np.ndarray
    known_probs: np.ndarray

    @classmethod
    def dirichlet(cls, task: TaskSpec, concentration=0.5) -> "CategoricalRewardBelief":
        """A Dirichlet prior on every pair: ``concentration`` is a number, ``[K]`` (per level)
        or ``[S, A, K]``."""
        levels = np.asarray(task.reward_levels, dtype=np.float64).copy()
        counts = np.broadcast_to(np.asarray(concentration, dtype=np.float64), levels.shape).copy()
        if not counts.min() > 0:
            raise ConfigError("categorical: reward_prior must be > 0")
        K = levels.shape[2]
        return cls(levels, counts, np.zeros(levels.shape[:2], dtype=np.bool_), np.full(levels.shape, 1.0 / K))

    @classmethod
    def known_rewards(cls, task: TaskSpec) -> "CategoricalRewardBelief":
        if task.known_reward_probs is None:
            raise ConfigError(f"known-rewards: environment {task.name!r} does not reveal its rewards")
        levels = np.asarray(task.reward_levels, dtype=np.float64).copy()
        return cls(levels, np.ones(levels.shape), np.ones(levels.shape[:2], dtype=np.bool_),
                   np.asarray(task.known_reward_probs, dtype=np.float64).copy())

    @property
    def scale(self) -> np.ndarray:
        """``[S, A]`` the largest level of each pair."""
        return self.levels.max(axis=-1)

    @property
    def flat(self) -> np.ndarray:
        """``[S, A]`` (bool) the pairs whose levels are all equal: their reward teaches nothing."""
        return self.levels.max(axis=-1) == self.levels.min(axis=-1)

    def level_index(self, s: int, a: int, reward: float) -> int:
        """The index of ``reward`` among the levels of ``(s, a)``."""
        hits = np.flatnonzero(self.levels[s, a] == reward)
        if hits.size == 0:
            raise ConfigError(f"categorical: the observed reward {reward!r} of (s, a) = ({s}, {a}) is not one of "
                              f"its levels {self.levels[s, a].tolist()}")
        return int(hits[0])

    def update(self, s: int, a: int, observed_reward: float | None):
        """Add 1 to the count of the observed level. A pair whose levels are all equal
        shows nothing (as a Bernoulli pair of scale 0)."""
        if observed_reward is None or self.known[s, a] or self.flat[s, a]:
            return
        self.counts[s, a, self.level_index(s, a, observed_reward)] += 1.0

    def probs(self) -> np.ndarray:
        """``[S, A, K]`` the posterior mean probability of each level (the predictive)."""
        est = self.counts / self.counts.sum(axis=-1, keepdims=True)
        return np.where(self.known[..., None], self.known_probs, est)

    def expected(self) -> np.ndarray:
        """``[S, A]`` the posterior expected reward of each pair."""
        return (self.probs() * self.levels).sum(axis=-1)

    def mean(self) -> np.ndarray:
        """``[S, A]`` the posterior expected reward (as :meth:`expected`)."""
        return self.expected()

    def sd(self) -> np.ndarray:
        """``[S, A]`` the posterior standard deviation of each pair's expected reward (the
        spread of the levels under the predictive over the total count plus one, the
        Dirichlet's variance of a linear function); 0 where the reward is known or all its
        levels are equal."""
        probs = self.probs()
        mean = (probs * self.levels).sum(axis=-1)
        spread = np.maximum((probs * self.levels ** 2).sum(axis=-1) - mean ** 2, 0.0)
        sd = np.sqrt(spread / (self.counts.sum(axis=-1) + 1.0))
        return np.where(self.known | self.flat, 0.0, sd)

    def sample_expected(self, rng: np.random.Generator) -> np.ndarray:
        """``[S, A]`` the expected rewards of one model drawn from the posterior."""
        probs = np.where(self.known[..., None], self.known_probs, _dirichlet_rows(rng, self.counts))
        return (probs * self.levels).sum(axis=-1)

    def optimistic_expected(self, bonus: float) -> np.ndarray:
        """``[S, A]`` ``min(max level, expected + bonus * (max - min level) / sqrt(total
        count))``: with the levels ``(0, scale)`` the Beta-Bernoulli rule; known pairs get no bonus."""
        hi, lo = self.levels.max(axis=-1), self.levels.min(axis=-1)
        expected = self.expected()
        ucb = np.minimum(hi, expected + bonus * (hi - lo) / np.sqrt(self.counts.sum(axis=-1)))
        return np.where(self.known, expected, ucb)

    def summary(self) -> dict:
        return {"reward_levels": self.levels.tolist(), "reward_counts": self.counts.tolist(),
                "reward_posterior_mean": self.expected().tolist()}

    def copy(self) -> "CategoricalRewardBelief":
        return CategoricalRewardBelief(self.levels.copy(), self.counts.copy(), self.known.copy(),
                                       self.known_probs.copy())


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

    rewards: RewardBelief | CategoricalRewardBelief
    transitions: TransitionBelief

    def update(self, s: int, a: int, observed_reward: float | None, s_next: int, episode_end: bool):
        """Bayes update on one real step. ``observed_reward=None`` is the null reward."""
        self.rewards.update(s, a, observed_reward)
        if not episode_end:
            self.transitions.update(s, a, s_next)

    def sample_model(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A full model ``(reward_means [S, A], transitions [S, A, S])`` from the posterior
        (Beta-Bernoulli rewards; :meth:`sample_expected_model` serves both kinds)."""
        r = self.rewards
        if not isinstance(r, RewardBelief):
            raise ConfigError("sample_model draws Bernoulli means; use sample_expected_model for categorical rewards")
        means = np.where(r.known, r.known_mean, rng.beta(r.alpha, r.beta))
        return means, self._sample_transitions(rng)

    def sample_expected_model(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A full model ``(expected rewards [S, A], transitions [S, A, S])`` from the posterior,
        for either kind of reward belief."""
        return self.rewards.sample_expected(rng), self._sample_transitions(rng)

    def _sample_transitions(self, rng: np.random.Generator) -> np.ndarray:
        t = self.transitions
        # A row whose gamma draws all underflowed (tiny pseudo-counts) puts all its mass on
        # its largest count, as the lazy sampler does (not a row of zeros).
        return np.where(t.known[..., None], t.known_probs, _dirichlet_rows(rng, t.counts))

    def copy(self) -> "Belief":
        return Belief(self.rewards.copy(), self.transitions.copy())
