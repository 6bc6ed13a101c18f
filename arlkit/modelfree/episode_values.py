"""One-episode values from a Q-learner's evidence: MCCH's ``Q_max`` and ``V_t``.

Both are undiscounted finite-horizon value iterations over ``steps`` steps from a given state,
on small ``[S, A]`` arrays, run once per MCCH decision (an episode boundary), never per step.

* :func:`optimistic_value` (``Q_max``): the best return consistent with the evidence. A
  never-queried pair pays its scale (the most it can pay); a queried pair the largest reward
  it has shown (a Bernoulli pair that has paid once counts at its scale, one that has only
  paid 0 at 0). Transitions: the task's if it reveals them; else a tried pair moves as it
  was seen to (the empirical distribution) and an untried pair to whichever state is best.
  On every Fork this is at most 1 once the first episode has been queried.
* :func:`greedy_value` (``V_t``): the expected return of the policy MCCH would exploit if it
  stopped now: greedy on the learner's Q-values with a never-taken pair's (initial) value read
  as 0, uniform over tied actions (as the learner breaks ties), each queried pair paying the
  mean of its observed rewards and a never-queried pair 0 (nothing about it is known yet; with
  categorical rewards whose largest level is below 0, that level).
  Transitions: the task's, else the empirical distribution; an untried pair leads nowhere
  (nothing after it counts: where it leads is not known yet).

With these choices ``V_t <= Q_max`` always: the same transitions for tried pairs, an observed
mean never above the observed maximum, and ``Q_max`` maximises over all policies. (A Beta
posterior mean would not do: it puts a pair that has only paid 0 above its observed maximum.)
If the task reveals the reward means, both use them.
"""

from __future__ import annotations

import numpy as np

from arlkit.problem import TaskSpec

__all__ = ["optimistic_value", "greedy_value", "evidence_arrays"]

_CONVERGED = 1e-10  # increments this close to constant: extrapolate the rest linearly


def _padded(rows, num_actions, width, fill) -> np.ndarray:
    out = np.full((len(rows), width), fill, dtype=np.float64)
    for s, (row, k) in enumerate(zip(rows, num_actions)):
        out[s, :k] = row
    return out


def evidence_arrays(learner) -> dict[str, np.ndarray]:
    """The learner's ragged statistics as padded float arrays: ``[S, A]`` ``count``, ``visits``,
    ``sum``, ``max``, ``scale``, ``q`` (``-inf`` at unavailable actions); ``[S, A, S]``
    ``next_counts``; ``[S, A]`` bool ``avail``."""
    k = learner.num_actions
    width = max(k)
    S = len(k)
    counts = np.zeros((S, width, S))
    for s, rows in enumerate(learner.next_counts):
        counts[s, :k[s]] = rows
    count = _padded(learner.reward_count, k, width, 0.0)
    return {"count": count, "visits": _padded(learner.visits, k, width, 0.0),
            "sum": _padded(learner.reward_sum, k, width, 0.0),
            "max": _padded(learner.reward_max, k, width, 0.0), "scale": _padded(learner.scale, k, width, 0.0),
            "q": _padded(learner.Q, k, width, -np.inf), "next_counts": counts,
            "avail": np.arange(width)[None, :] < np.asarray(k)[:, None]}


def _iterate(step, v: np.ndarray, steps: int, linear: bool) -> np.ndarray:
    """``steps`` applications of ``step`` to ``v``. Once two increments in a row are equal,
    the rest are too and are added linearly: for a ``linear`` step (a policy's evaluation,
    ``v -> r + P v``) because the next increment is ``P`` times this one; for value iteration
    only when the increment is the same in every state (a constant shift commutes with it)."""
    prev = None
    for k in range(steps):
        new = step(v)
        delta = new - v
        v = new
        if (prev is not None and np.abs(delta - prev).max() < _CONVERGED
                and (linear or delta.max() - delta.min() < _CONVERGED)):
            return v + (steps - k - 1) * delta
        prev = delta
    return v


def _transitions(task: TaskSpec, ev) -> tuple[np.ndarray, np.ndarray]:
    """``[S, A, S]`` the empirical (or known) transition rows and ``[S, A]`` whether each
    pair's row is known or was observed."""
    if task.known_transitions is not None:
        probs = np.asarray(task.known_transitions, dtype=np.float64)
        return probs, np.ones(probs.shape[:2], dtype=bool)
    counts = ev["next_counts"]
    n = counts.sum(axis=2)
    tried = n > 0
    return counts / np.where(tried, n, 1.0)[:, :, None], tried


def _known_means(task: TaskSpec, ev) -> np.ndarray | None:
    """``[S, A]`` the expected rewards the task reveals, or ``None``."""
    known = task.known_expected_rewards()
    return None if known is None else np.asarray(known, dtype=np.float64)


def optimistic_value(task: TaskSpec, learner, state: int, steps: int, ev=None) -> float:
    """``Q_max``: the largest ``steps``-step return from ``state`` consistent with the evidence."""
    ev = evidence_arrays(learner) if ev is None else ev
    known = _known_means(task, ev)
    reward = known if known is not None else np.where(ev["count"] > 0, ev["max"], ev["scale"])
    reward = np.where(ev["avail"], reward, -np.inf)
    probs, tried = _transitions(task, ev)

    def step(v):
        cont = np.where(tried, probs @ v, v.max())
        return (reward + cont).max(axis=1)

    return float(_iterate(step, np.zeros(task.num_states), int(steps), linear=False)[state])


def _exploiting_policy(ev) -> np.ndarray:
    """``[S, A]`` the exploiting policy: greedy on the learner's Q-values, with a never-taken
    pair's (initial, perhaps optimistic) value read as 0, uniform over tied actions."""
    q = np.where((ev["visits"] > 0) | ~ev["avail"], ev["q"], 0.0)
    best = (q == q.max(axis=1, keepdims=True)) & ev["avail"]
    return best / best.sum(axis=1, keepdims=True)


def greedy_value(task: TaskSpec, learner, state: int, steps: int, ev=None) -> float:
    """``V_t``: the expected ``steps``-step return from ``state`` of the exploiting policy with
    each pair paying its observed mean reward (0 if never queried)."""
    ev = evidence_arrays(learner) if ev is None else ev
    known = _known_means(task, ev)
    # A never-queried pair pays 0, or its largest level if that is below 0 (all its rewards
    # are costs), so that V_t stays at most Q_max.
    observed = np.where(ev["count"] > 0, ev["sum"] / np.maximum(ev["count"], 1.0), np.minimum(ev["scale"], 0.0))
    reward = known if known is not None else observed
    probs, _ = _transitions(task, ev)  # an untried pair's row is all 0: nothing after it is known
    pi = _exploiting_policy(ev)
    r_pi = (pi * reward).sum(axis=1)
    p_pi = np.einsum("sa,sak->sk", pi, probs)
    v = _iterate(lambda v: r_pi + p_pi @ v, np.zeros(task.num_states), int(steps), linear=True)
    return float(v[state])
