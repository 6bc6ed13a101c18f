"""The search's belief model: the root belief as flat arrays, and one simulated step of the
model a simulation follows, sampled lazily and marginalised.

A simulation follows one model from the root posterior (root sampling), touched lazily (lazy
sampling) and in fact never drawn: with conjugate beliefs the reward means and transition rows
are marginalised out, each draw coming from the posterior predictive given the simulation's own
earlier draws (a Polya urn; same joint law, see :func:`sim_step`), kept in
:class:`ModelScratch`. The search loop (:mod:`arlkit.search.kernel`) calls :func:`sim_step`
(Beta-Bernoulli rewards) or :func:`sim_step_levels` (categorical rewards), inlined.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from arlkit.search.parts import BeliefView
from arlkit.search.rng import uniform

# Inlined into the search loop (numba IR inlining), as the loop's own helpers are.
_inline_jit = nb.njit(cache=True, nogil=True, _nrt=False, inline="always")

__all__ = ["BetaRewardArrays", "CategoricalRewardArrays", "TransitionArrays", "BeliefArrays", "ModelScratch",
           "CategoricalModelScratch", "new_model_scratch", "mean_rewards", "belief_view",
           "sim_step", "sim_step_levels", "draw_next_state"]


class BetaRewardArrays(NamedTuple):
    """A Beta-Bernoulli reward belief, all ``[S, A]``: ``alpha``, ``beta``, ``known`` (bool:
    a point mass at ``known_mean``), ``known_mean``, ``scale`` (a reward is
    ``scale * Bernoulli(mean)``), and ``mean_reward`` (see :class:`CategoricalRewardArrays`:
    each pair's predictive mean reward given the root belief alone). Read by :func:`sim_step`.
    """

    alpha: np.ndarray
    beta: np.ndarray
    known: np.ndarray
    known_mean: np.ndarray
    scale: np.ndarray
    mean_reward: np.ndarray


class CategoricalRewardArrays(NamedTuple):
    """A categorical reward belief (a pair's reward takes one of ``K`` levels, a Dirichlet
    belief over them): ``levels [S, A, K]`` (the reward values), ``level_counts [S, A, K]``
    (Dirichlet counts; a ``known`` pair's level probabilities), ``level_total [S, A]``
    (their sums; 1 for a known pair), ``known [S, A]`` (bool), and ``mean_reward [S, A]``.
    Read by :func:`sim_step_levels`, which a kernel composed with ``categorical=True`` calls.
    Beta-Bernoulli is the case ``K = 2``, levels ``(0, scale)``, counts ``(beta, alpha)``.

    In both layouts ``mean_reward`` is each pair's predictive mean reward given the root
    belief alone (what an unobserved step earns in a simulation that has not observed the
    pair), computed by :func:`mean_rewards` with the kernel's own operations, so it is bit for
    bit the value the kernel would otherwise compute. A query child is keyed by the reward's
    index (``TreeArrays.node_reward``: the Bernoulli bit, or the level).
    """

    levels: np.ndarray
    level_counts: np.ndarray
    level_total: np.ndarray
    known: np.ndarray
    mean_reward: np.ndarray


def mean_rewards(rewards) -> np.ndarray:
    """``float64 [S, A]``: the ``mean_reward`` of ``rewards`` (a :class:`BetaRewardArrays` or
    :class:`CategoricalRewardArrays`, whose own ``mean_reward`` is not read), in the order of
    operations of :func:`sim_step` (or :func:`sim_step_levels`) with no draws of its own, so
    that the kernel's shortcut changes no number."""
    if isinstance(rewards, BetaRewardArrays):
        p = np.where(rewards.known, rewards.known_mean, (rewards.alpha + 0.0) / (rewards.alpha + rewards.beta + 0.0))
        return p * rewards.scale
    total = rewards.level_total + 0.0
    out = np.zeros(total.shape)
    for k in range(rewards.levels.shape[2]):
        v = rewards.levels[:, :, k]
        out = np.where(v != 0.0, out + (rewards.level_counts[:, :, k] + 0.0) / total * v, out)
    return out


class TransitionArrays(NamedTuple):
    """The transition belief, Dirichlet per row: ``counts [S, A, S]``, ``known [S, A]``
    (bool: the row is ``known_probs [S, A, S]``), ``total [S, A]`` (``counts.sum(-1)``)."""

    counts: np.ndarray
    known: np.ndarray
    known_probs: np.ndarray
    total: np.ndarray


class BeliefArrays(NamedTuple):
    """The root belief: ``rewards`` (:class:`BetaRewardArrays` or :class:`CategoricalRewardArrays`:
    each kind its own layout, and the kernel compiled for it), ``transitions`` (:class:`TransitionArrays`)."""

    rewards: BetaRewardArrays | CategoricalRewardArrays
    transitions: TransitionArrays


class ModelScratch(NamedTuple):
    """The simulation's own draws from its marginalised model (Beta-Bernoulli rewards),
    stamped by simulation id so that a new simulation starts afresh without clearing
    anything: observed successes ``reward_hits [S, A]`` and draws ``reward_draws [S, A]``
    with ``reward_stamp`` (int64 ``[S, A]``); next-state counts ``next_counts [S, A, S]``
    with ``next_stamp`` (int64 ``[S, A]``) and totals ``next_total [S, A]``."""

    reward_hits: np.ndarray
    reward_draws: np.ndarray
    reward_stamp: np.ndarray
    next_counts: np.ndarray
    next_stamp: np.ndarray
    next_total: np.ndarray


class CategoricalModelScratch(NamedTuple):
    """:class:`ModelScratch` for categorical rewards: the draws of each level
    ``reward_level_draws [S, A, K]`` in place of the successes (their total in
    ``reward_draws``)."""

    reward_level_draws: np.ndarray
    reward_draws: np.ndarray
    reward_stamp: np.ndarray
    next_counts: np.ndarray
    next_stamp: np.ndarray
    next_total: np.ndarray


def new_model_scratch(num_states: int, num_actions: int, num_levels: int = 0):
    """A zeroed :class:`ModelScratch`, or with ``num_levels`` (K > 0) a
    :class:`CategoricalModelScratch`."""
    S, A = num_states, num_actions
    common = (np.zeros((S, A)), np.zeros((S, A), dtype=np.int64), np.zeros((S, A, S)),
              np.zeros((S, A), dtype=np.int64), np.zeros((S, A)))
    if num_levels:
        return CategoricalModelScratch(np.zeros((S, A, num_levels)), *common)
    return ModelScratch(np.zeros((S, A)), *common)


def _read_only(a: np.ndarray) -> np.ndarray:
    view = a.view()
    view.flags.writeable = False
    return view


def belief_view(belief: BeliefArrays, cost: float) -> BeliefView:
    """The :class:`BeliefView` of ``belief`` (read-only views of its arrays, no copies) with
    the query cost ``cost``."""
    r, tr = belief.rewards, belief.transitions
    # One view type for every belief kind, so that a part compiles once against it: the
    # fields of the other kind are constant placeholders (BeliefView's docstring says which).
    if isinstance(r, BetaRewardArrays):
        alpha, beta, level_counts = r.alpha, r.beta, _NO_LEVELS
    else:
        alpha = beta = np.ones(r.known.shape)
        level_counts = r.level_counts
    return BeliefView(_read_only(r.mean_reward), _read_only(alpha), _read_only(beta),
                      _read_only(level_counts), _read_only(r.known), _read_only(tr.counts), float(cost))


#: What a part reading a Beta-Bernoulli belief's ``reward_level_counts`` sees.
_NO_LEVELS = np.zeros((1, 1, 1))


@_inline_jit
def _categorical(probs, s, a, S):
    """A draw from the row ``probs[s, a]`` (indexed in place: no view per draw)."""
    x = uniform()
    acc = 0.0
    for j in range(S - 1):
        acc += probs[s, a, j]
        if x < acc:
            return j
    return S - 1


@_inline_jit
def sim_step(s, a, sim_id, belief, model, settings, observed, episode_end):
    """One step of the simulation's lazily sampled model: ``(reward, next_state, episode_end)``;
    ``episode_end`` says whether this step ends its episode (then the next state is the reset).

    Rewards are marginalised: the Beta-Bernoulli predictive given the posterior and this
    simulation's own observed draws of (s, a). An ``observed`` reward is drawn from it (the
    tree branches on it, and a learner may use it); an unobserved one is replaced by the
    predictive mean, its expectation given everything the simulation has seen. Nothing
    downstream depends on an unobserved draw, so every Q keeps its expectation while the
    noise of rewards nobody observes (and of their unknown means) leaves the estimates
    (Rao-Blackwellisation); it also saves a random number.
    """
    rw = belief.rewards
    tr = belief.transitions
    # A pair this simulation has not observed (or a known one) is predicted by the root
    # belief alone: its mean reward is precomputed, which saves a rollout step (that never
    # observes) a division and the stamp's reset.
    fresh = rw.known[s, a] or model.reward_stamp[s, a] != sim_id
    if observed:
        if rw.known[s, a]:
            p = rw.known_mean[s, a]
        else:
            if fresh:
                model.reward_hits[s, a] = 0.0
                model.reward_draws[s, a] = 0.0
                model.reward_stamp[s, a] = sim_id
            p = (rw.alpha[s, a] + model.reward_hits[s, a]) / (rw.alpha[s, a] + rw.beta[s, a] + model.reward_draws[s, a])
        reward = 0.0
        hit = uniform() < p
        if hit:
            reward = rw.scale[s, a]
        if not rw.known[s, a]:
            model.reward_draws[s, a] += 1.0
            if hit:
                model.reward_hits[s, a] += 1.0
    elif fresh:
        reward = rw.mean_reward[s, a]
    else:
        p = (rw.alpha[s, a] + model.reward_hits[s, a]) / (rw.alpha[s, a] + rw.beta[s, a] + model.reward_draws[s, a])
        reward = p * rw.scale[s, a]
    nxt, ended = draw_next_state(s, a, sim_id, tr, model, settings, episode_end)
    return reward, nxt, ended


@_inline_jit
def sim_step_levels(s, a, sim_id, belief, model, settings, observed, episode_end):
    """:func:`sim_step` for categorical rewards: ``(reward, level, next_state, episode_end)``.

    The reward is marginalised as a Polya urn over the levels: level ``k`` has predictive
    probability ``(level_counts[k] + draws[k]) / (level_total + draws)`` given the posterior
    and this simulation's own observed draws of (s, a) (the Dirichlet-multinomial, as for
    the transitions). A ``known`` pair carries its probabilities as counts with a total of 1
    and is never drawn into, so the same expression gives them exactly. An ``observed``
    reward draws a level (the tree branches on its index); an unobserved one is the
    predictive mean, ``sum_k p_k * levels[k]`` (``level`` is then -1; levels of 0 add
    nothing and are skipped). The levels are tried from the last down, so that with the two
    levels ``(0, scale)`` and counts ``(beta, alpha)`` every number, and every draw, is that
    of :func:`sim_step`.
    """
    rw = belief.rewards
    tr = belief.transitions
    K = rw.levels.shape[2]
    known = rw.known[s, a]
    fresh = known or model.reward_stamp[s, a] != sim_id
    if not observed and fresh:
        # as in sim_step: the root belief's predictive mean, precomputed
        nxt, ended = draw_next_state(s, a, sim_id, tr, model, settings, episode_end)
        return rw.mean_reward[s, a], -1, nxt, ended
    if not known and fresh:
        for k in range(K):
            model.reward_level_draws[s, a, k] = 0.0
        model.reward_draws[s, a] = 0.0
        model.reward_stamp[s, a] = sim_id
    total = rw.level_total[s, a] + model.reward_draws[s, a]
    level = -1
    if observed:
        x = uniform()
        acc = 0.0
        level = 0
        for k in range(K - 1, 0, -1):
            acc += (rw.level_counts[s, a, k] + model.reward_level_draws[s, a, k]) / total
            if x < acc:
                level = k
                break
        reward = rw.levels[s, a, level]
        if not known:
            model.reward_level_draws[s, a, level] += 1.0
            model.reward_draws[s, a] += 1.0
    else:
        reward = 0.0
        for k in range(K):
            v = rw.levels[s, a, k]
            if v != 0.0:
                reward += (rw.level_counts[s, a, k] + model.reward_level_draws[s, a, k]) / total * v
    nxt, ended = draw_next_state(s, a, sim_id, tr, model, settings, episode_end)
    return reward, level, nxt, ended


@_inline_jit
def draw_next_state(s, a, sim_id, tr, model, settings, episode_end):
    """The next state of (s, a) in the simulation's marginalised model: ``(next_state,
    episode_end)`` (the reset to the start state after an episode's last step)."""
    if episode_end:
        return settings.start_state, True
    S = tr.counts.shape[2]
    if tr.known[s, a]:
        return _categorical(tr.known_probs, s, a, S), False
    # The row is never drawn either: a Polya urn over the posterior counts plus this simulation's
    # own draws from (s, a) gives the same joint distribution of next states as drawing
    # the row from its Dirichlet once and then sampling from it (exchangeability), with no
    # gamma draws (S of them per row, about 50 ns each, were two thirds of the time).
    if model.next_stamp[s, a] != sim_id:
        for j in range(S):
            model.next_counts[s, a, j] = 0.0
        model.next_total[s, a] = 0.0
        model.next_stamp[s, a] = sim_id
    x = uniform() * (tr.total[s, a] + model.next_total[s, a])
    acc = 0.0
    nxt = S - 1
    for j in range(S):
        acc += tr.counts[s, a, j] + model.next_counts[s, a, j]
        if x < acc:
            nxt = j
            break
    model.next_counts[s, a, nxt] += 1.0
    model.next_total[s, a] += 1.0
    return nxt, False
