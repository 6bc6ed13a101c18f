"""The exact solver's view of a problem: which reward pairs carry counts, which pairs are
exchangeable, the bound on the total count, and the estimate of the number of belief states.

Reward pairs ``(s, a)`` fall into three kinds:

* **fixed**: the rewards are known, or all the pair's levels are equal (a Bernoulli scale of
  0), or ``s`` is never reached: the expected reward is a constant and nothing is learned;
* **prior** (with ``reduce``): ``s`` has a single action and is never reached, within an
  episode, from a state with a choice. Its visits are the same under every policy, and its
  rewards are independent of every other pair's, so by the tower rule it contributes its
  prior mean per visit whatever is observed, and nothing it shows can change a decision.
  The counts are dropped exactly (Late Fork's unavoidable steps);
* **counted**: everything else; ``K`` counts each, one per reward level (Beta-Bernoulli:
  ``K = 2``, successes and failures, the levels ``(scale, 0)``; a categorical belief: its
  Dirichlet's levels, in the task's order).

With ``reduce``, counted pairs in the same state with the same prior, levels and transition
row are exchangeable (swapping them is a symmetry of the Bayes-adaptive problem), so a
belief is stored once for all orderings of their count tuples (the bandit's identical arms).
"""

from __future__ import annotations

import math
import os

import attrs
import numpy as np

from arlkit.belief import CategoricalRewardBelief, RewardBelief, TransitionBelief
from arlkit.errors import ConfigError
from arlkit.exact.kernels import KernelModel
from arlkit.problem import TaskSpec

__all__ = ["ExactModel", "build_model", "budget_message", "SUPPORTED", "available_memory"]

SUPPORTED = ("k-armed bandits and tabular MDPs with known transitions and Beta-Bernoulli, categorical "
             "(Dirichlet over levels) or known rewards, in ARL or regular RL")

_INT_LIMIT = 2 ** 62


@attrs.frozen(eq=False)
class ExactModel:
    """A problem prepared for the exact solver.

    Fields:
        task: the agent's view of the problem.
        kernel: the flat arrays the compiled kernels read (:class:`KernelModel`).
        counted: ``[P]`` the ``(s, a)`` of each counted pair, in slot order.
        prior_pairs: ``[U]`` the ``(s, a)`` of each pair whose counts were dropped as
            decision-irrelevant (its prior mean stands for it).
        prior_counts, prior_levels: ``[U, K]`` their priors (Dirichlet concentrations per
            level) and levels, in the kernel's level order.
        prior_visits: ``[T, S, U]`` expected discounted visits of each such pair from step t
            in state s on (the same under every policy).
        groups: ``[G]`` the slot ranges ``(lo, hi)`` of the exchangeable groups (size >= 2).
        reach: ``[T, S]`` bool, whether state s can be occupied at step t.
        estimate: the upper bound on the number of belief states (see :func:`build_model`).
        estimate_complete: False if the count stopped early, past 1000 x ``budget`` (then
            ``estimate`` is the part of the bound counted so far).
        bound_exact: whether the bound is known to equal the number of reachable beliefs
            (one state: a bandit).
        reduce: whether the exact reductions (exchangeable and prior pairs) are on.
        levels: ``[S, A, K]`` every pair's levels in the kernel's order (Beta: ``(scale, 0)``).
        reversed_levels: whether that order is the task's ``reward_levels`` reversed (a
            Beta-Bernoulli belief: the task says ``(0, scale)``).
    """

    task: TaskSpec
    kernel: KernelModel
    counted: tuple
    prior_pairs: tuple
    prior_counts: np.ndarray
    prior_levels: np.ndarray
    prior_visits: np.ndarray
    groups: tuple
    reach: np.ndarray
    estimate: int
    estimate_complete: bool
    bound_exact: bool
    reduce: bool
    levels: np.ndarray = None
    reversed_levels: bool = False

    @property
    def num_levels(self) -> int:
        """``K``: the counts per counted pair (2 for Beta-Bernoulli rewards)."""
        return int(self.kernel.num_levels)

    @property
    def num_counts(self) -> int:
        """``d``: the length of a count vector (``K`` per counted pair)."""
        return self.num_levels * len(self.counted)


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (MemAvailable), or None if unknown."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def budget_message(task: TaskSpec, estimate: int, complete: bool, max_states: int) -> str:
    """The one-line refusal of a problem whose belief-state bound exceeds ``max_states``."""
    est = f"up to {estimate:,}" if complete else f"more than {estimate:,}"
    return (f"bayes-optimal: {task.name or 'the problem'} over {task.horizon} steps has {est} belief states "
            f"(by the bound of docs/exact.md), over the budget max_states={max_states:,}; shorten the horizon, "
            f"learn fewer reward pairs, or raise max_states")


def _reachability(task: TaskSpec, edge: np.ndarray):
    """``reach`` ``[T, S]``: s can be occupied at t; ``after_choice`` ``[T, S]``: s can be
    reached at t from a state with a choice earlier in the same episode."""
    T, S = task.horizon, task.num_states
    choice = task.num_actions >= 2
    reach = np.zeros((T, S), dtype=bool)
    after_choice = np.zeros((T, S), dtype=bool)
    reach[0, task.start_state] = True
    for t in range(T - 1):
        if task.episode_end_at(t):
            reach[t + 1, task.start_state] = True  # the reset; nothing carries over
        else:
            reach[t + 1] = (reach[t][:, None] & edge).any(axis=0)
            src = reach[t] & (after_choice[t] | choice)
            after_choice[t + 1] = (src[:, None] & edge).any(axis=0)
    return reach, after_choice


def _multiset_gf(m: int, g: int, degree: int, K: int = 2) -> np.ndarray:
    """Coefficients (up to ``degree``) of the generating function, by total count, of the
    multisets of ``g`` count tuples ``(n_1, ..., n_K)`` with total at most ``m`` (Polya:
    Newton's identity over the power sums ``f(x^j)``; ``C(k + K - 1, K - 1)`` tuples total k)."""
    f = np.zeros(degree + 1)
    for k in range(min(m, degree) + 1):
        f[k] = float(math.comb(k + K - 1, K - 1))
    power = [None]
    for j in range(1, g + 1):
        pj = np.zeros(degree + 1)
        idx = np.arange(0, degree // j + 1)
        pj[idx * j] = f[idx]
        power.append(pj)
    h = [np.eye(1, degree + 1)[0]]
    for n in range(1, g + 1):
        acc = np.zeros(degree + 1)
        for j in range(1, n + 1):
            acc += np.convolve(power[j], h[n - j])[:degree + 1]
        h.append(acc / n)
    return h[g]


def _count_bound(groups_by_state: dict, visits: dict, total: int, K: int = 2) -> float:
    """How many canonical count vectors have at most ``visits[s]`` counts at each state s
    and at most ``total`` in all."""
    poly = np.zeros(total + 1)
    poly[0] = 1.0
    for s, sizes in groups_by_state.items():
        ms = min(visits[s], total)
        here = np.zeros(ms + 1)
        here[0] = 1.0
        for g in sizes:
            here = np.convolve(here, _multiset_gf(ms, g, ms, K))[:ms + 1]
        poly = np.convolve(poly, here)[:total + 1]
    return float(poly.sum())


def _estimate(task, reach, counted_states, groups_by_state, budget, K=2):
    """An upper bound on the belief states ``(t, s, c)`` for t < T: at each step, the number
    of states s that can be occupied times the number of canonical count vectors whose total
    at each state is at most that state's possible visits so far, and whose grand total is
    at most the number of steps so far at which a counted pair could be visited. Exact for a
    bandit. Counting stops past 1000 x ``budget``: returns ``(count, complete)``."""
    T = task.horizon
    running = 0.0
    visits = {s: 0 for s in counted_states}
    total = 0
    cache = {}
    for t in range(T):
        key = (total, tuple(visits[s] for s in counted_states))
        if key not in cache:
            cache[key] = _count_bound(groups_by_state, visits, total, K)
        running += float(reach[t].sum()) * cache[key]
        if budget is not None and running > 1000.0 * budget and t + 1 < T:
            return int(round(running)), False  # far past the budget: enough to refuse
        if any(reach[t, s] for s in counted_states):
            total += 1
        for s in counted_states:
            visits[s] += int(reach[t, s])
    return int(round(running)), True


def _prior_visits(task, trans, pairs, reach) -> np.ndarray:
    """``[T, S, U]`` expected discounted visits of each prior pair from (t, s) on. Any policy
    gives the same numbers for a prior pair; this takes action 0 everywhere."""
    T, S = task.horizon, task.num_states
    U = len(pairs)
    W = np.zeros((T, S, U))
    hit = np.zeros((S, U))
    for u, (s, _a) in enumerate(pairs):
        hit[s, u] = 1.0
    for t in range(T - 1, -1, -1):
        W[t] = hit
        if t + 1 < T:
            if task.episode_end_at(t):
                W[t] += task.discount * W[t + 1, task.start_state][None, :]
            else:
                W[t] += task.discount * (trans[:, 0, :] @ W[t + 1])
    return W


def _reward_tables(rewards, avail: np.ndarray):
    """``(levels, prior, known, known_probs)``, each ``[S, A, K]`` but ``known`` ``[S, A]``,
    in the kernel's level order: a Beta-Bernoulli belief as the levels ``(scale, 0)`` with the
    prior ``(alpha, beta)`` (successes first, as the counts were always laid out); a
    categorical belief as it is."""
    if isinstance(rewards, CategoricalRewardBelief):
        return (rewards.levels, rewards.counts, rewards.known, rewards.known_probs, False)
    if not isinstance(rewards, RewardBelief):
        raise ConfigError(f"bayes-optimal: the reward belief {type(rewards).__name__} is not supported; "
                          f"supported: {SUPPORTED}")
    scale = np.where(avail, rewards.scale, 0.0)
    levels = np.stack([scale, np.zeros_like(scale)], axis=-1)
    prior = np.stack([rewards.alpha, rewards.beta], axis=-1)
    known_probs = np.stack([rewards.known_mean, 1.0 - rewards.known_mean], axis=-1)
    return levels, prior, rewards.known, known_probs, True


def build_model(task: TaskSpec, rewards, transitions: TransitionBelief, *, reduce: bool = True,
                budget: int | None = None) -> ExactModel:
    """Prepare ``task`` under the prior ``rewards`` (a Beta-Bernoulli or categorical belief)
    and ``transitions`` for the exact solver.

    Refuses (:class:`ConfigError`, one line) anything but known transitions and Beta,
    categorical or known rewards. ``budget`` lets the state estimate stop counting once it is
    exceeded.
    """
    S, A, T = task.num_states, task.max_actions, task.horizon
    avail = np.arange(A)[None, :] < task.num_actions[:, None]
    if not bool(np.all(transitions.known[avail])):
        raise ConfigError(f"bayes-optimal: the transitions of {task.name or 'this problem'} are not known to the "
                          f"agent (transitions=known-transitions is needed); supported: {SUPPORTED}")
    trans = np.where(avail[..., None], transitions.known_probs, 0.0)
    edge = (avail[..., None] & (trans > 0)).any(axis=1)
    reach, after_choice = _reachability(task, edge)
    reached = reach.any(axis=0)
    levels, prior, known, known_probs, reversed_levels = _reward_tables(rewards, avail)
    levels = np.where(avail[..., None], levels, 0.0)
    K = int(levels.shape[2])
    # Beta-Bernoulli: scale * (known_mean or alpha / (alpha + beta)), as a sum over the two levels.
    prior_probs = prior / prior.sum(axis=-1, keepdims=True)
    fixed_mean = (np.where(known[..., None], known_probs, prior_probs) * levels).sum(axis=-1)
    rbar_fixed = np.where(avail, fixed_mean, 0.0)
    informative = levels.max(axis=-1) > levels.min(axis=-1)
    learnable = avail & ~known & informative & reached[:, None]
    irrelevant = np.zeros((S, A), dtype=bool)
    if reduce:
        for s in range(S):
            if task.num_actions[s] == 1 and not bool(after_choice[reach[:, s], s].any()):
                irrelevant[s, 0] = True
    prior_mask = learnable & irrelevant
    counted_mask = learnable & ~irrelevant

    # Slots, grouped so that exchangeable pairs are contiguous.
    groups: dict = {}
    for s in range(S):
        for a in range(A):
            if counted_mask[s, a]:
                sig = (s, prior[s, a].tobytes(), levels[s, a].tobytes(), trans[s, a].tobytes()) if reduce else (s, a)
                groups.setdefault(sig, []).append((s, a))
    counted = [pair for members in groups.values() for pair in members]
    P = len(counted)
    pair_slot = np.full((S, A), -1, dtype=np.int64)
    for j, (s, a) in enumerate(counted):
        pair_slot[s, a] = j
    lo, ranges, groups_by_state = 0, [], {}
    for members in groups.values():
        if len(members) >= 2:
            ranges.append((lo, lo + len(members)))
        groups_by_state.setdefault(members[0][0], []).append(len(members))
        lo += len(members)
    counted_states = sorted(groups_by_state)

    # Encoding: counts total at most the number of steps where a counted pair may be visited.
    max_total = int(sum(1 for t in range(T) if any(reach[t, s] for s in counted_states)))
    d = K * P
    rank_space = math.comb(max_total + d, d)
    estimate, complete = _estimate(task, reach, counted_states, groups_by_state, budget, K)
    if rank_space * S >= _INT_LIMIT:
        if budget is not None and estimate > budget:
            raise ConfigError(budget_message(task, estimate, complete, budget))
        raise ConfigError(f"bayes-optimal: {P} reward pairs of {K} levels to learn over {max_total} steps is too "
                          f"many for the exact solver's state encoding; supported: {SUPPORTED}, with few pairs")
    # The kernels read only C(n, k) with n - k <= max_total, all at most rank_space.
    binom = np.zeros((max_total + d + 1, d + 1), dtype=np.int64)
    for n in range(max_total + d + 1):
        for k in range(max(0, n - max_total), min(n, d) + 1):
            binom[n, k] = math.comb(n, k)

    succ_n = np.zeros((S, A), dtype=np.int64)
    succ_s = np.zeros((S, A, S), dtype=np.int64)
    succ_p = np.zeros((S, A, S))
    for s in range(S):
        for a in range(int(task.num_actions[s])):
            nz = np.flatnonzero(trans[s, a] > 0)
            succ_n[s, a] = nz.size
            succ_s[s, a, :nz.size] = nz
            succ_p[s, a, :nz.size] = trans[s, a, nz]
    counted_prior = np.array([prior[p] for p in counted], dtype=np.float64).reshape(P, K)
    prior_sum = np.zeros(P)
    for k in range(K):  # left to right, as a Beta posterior adds alpha + beta
        prior_sum = prior_sum + counted_prior[:, k]
    kernel = KernelModel(
        num_actions=task.num_actions.astype(np.int64), pair_slot=pair_slot, rbar_fixed=rbar_fixed.astype(np.float64),
        succ_n=succ_n, succ_s=succ_s, succ_p=succ_p, prior=counted_prior, prior_sum=prior_sum,
        levels=np.array([levels[p] for p in counted], dtype=np.float64).reshape(P, K), num_levels=K,
        group_lo=np.array([r[0] for r in ranges], dtype=np.int64),
        group_hi=np.array([r[1] for r in ranges], dtype=np.int64),
        binom=binom, horizon=int(T), episode_length=int(task.steps_per_episode), start_state=int(task.start_state),
        discount=float(task.discount), cost=0.0 if task.regular_rl else float(task.query_cost),
        regular_rl=bool(task.regular_rl), max_total=max_total, rank_space=int(rank_space))
    prior_pairs = tuple((int(s), int(a)) for s, a in zip(*np.nonzero(prior_mask)))
    return ExactModel(
        task=task, kernel=kernel, counted=tuple((int(s), int(a)) for s, a in counted), prior_pairs=prior_pairs,
        prior_counts=np.array([prior[p] for p in prior_pairs], dtype=np.float64).reshape(len(prior_pairs), K),
        prior_levels=np.array([levels[p] for p in prior_pairs], dtype=np.float64).reshape(len(prior_pairs), K),
        prior_visits=_prior_visits(task, trans, prior_pairs, reach),
        groups=tuple(ranges), reach=reach, estimate=estimate, estimate_complete=complete, bound_exact=S == 1,
        reduce=bool(reduce), levels=levels, reversed_levels=reversed_levels)
