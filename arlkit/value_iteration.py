"""Exact solvers on a known MDP: finite-horizon value iteration and policy evaluation."""

from __future__ import annotations

import numpy as np

from arlkit.limits import check_array
from arlkit.problem import ARLProblem

__all__ = ["finite_horizon_q", "optimal_expected_return", "random_expected_return"]


def _expected_rewards(problem: ARLProblem) -> np.ndarray:
    return problem.expected_rewards()


def finite_horizon_q(problem: ARLProblem, discount: float | None = None, *, owner: str | None = None,
                     expected_rewards: np.ndarray | None = None) -> np.ndarray:
    """``[horizon, S, A]`` optimal Q-values of the non-query MDP over the whole horizon.

    Episode resets are part of the dynamics: after an episode's last step the next state is
    ``start_state``. Unavailable actions get ``-inf``. A table past the per-array memory bound
    is refused first (one line naming ``owner``, default the problem's name).
    ``expected_rewards`` ``[S, A]`` replaces the problem's own (a model an agent plans in).
    """
    gamma = problem.discount if discount is None else discount
    T, S, A = problem.horizon, problem.num_states, problem.max_actions
    check_array(owner or problem.name, "its Q table [horizon, S, A]", (T, S, A))
    R = _expected_rewards(problem) if expected_rewards is None else np.asarray(expected_rewards, dtype=np.float64)
    avail = problem.available_mask()
    Q = np.empty((T, S, A))
    v_next = np.zeros(S)
    L = problem.steps_per_episode
    for t in range(T - 1, -1, -1):
        if (t + 1) % L == 0:
            cont = np.full((S, A), v_next[problem.start_state])
        else:
            cont = problem.transitions @ v_next
        q = R + gamma * cont
        q[~avail] = -np.inf
        Q[t] = q
        v_next = q.max(axis=1)
    return Q


def _evaluate(problem: ARLProblem, policy: np.ndarray) -> float:
    """Undiscounted expected earned reward of a ``[horizon, S, A]`` stochastic policy."""
    T, S = problem.horizon, problem.num_states
    R = _expected_rewards(problem)
    dist = np.zeros(S)
    dist[problem.start_state] = 1.0
    total = 0.0
    L = problem.steps_per_episode
    for t in range(T):
        sa = dist[:, None] * policy[t]
        total += float((sa * R).sum())
        if (t + 1) % L == 0:
            dist = np.zeros(S)
            dist[problem.start_state] = 1.0
        else:
            dist = np.einsum("sa,sak->k", sa, problem.transitions)
    return total


def greedy_policy(Q: np.ndarray) -> np.ndarray:
    """``[T, S, A]`` deterministic policy taking the first maximising action."""
    best = Q.argmax(axis=2)
    pol = np.zeros_like(Q)
    T, S = best.shape
    pol[np.arange(T)[:, None], np.arange(S)[None, :], best] = 1.0
    return pol


def optimal_expected_return(problem: ARLProblem) -> float:
    """Expected (undiscounted) earned reward of the optimal non-query policy."""
    return _evaluate(problem, greedy_policy(finite_horizon_q(problem)))


def random_expected_return(problem: ARLProblem) -> float:
    """Expected earned reward of the uniformly random non-query policy."""
    avail = problem.available_mask().astype(float)
    pol = np.broadcast_to(avail / avail.sum(1, keepdims=True), (problem.horizon,) + avail.shape)
    return _evaluate(problem, pol)
