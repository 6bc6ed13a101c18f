"""Backward induction over the reachable belief states, and what the solution answers:
V* and Q* at any belief, the decision, and the exact forward evaluation on true means.

The recursion (``gamma`` the task's discount, ``p_k`` the posterior predictive of the pair's
level ``k`` (Beta-Bernoulli: ``p, 1 - p`` for success and failure), ``rbar = sum_k level_k
p_k``, ``s''`` the next state or ``start_state`` after an episode's last step,
``V(T, .) = 0``)::

    Q(0, a) = rbar     + gamma * sum_s' P(s'|s,a) V(t+1, s'', b)
    Q(1, a) = rbar - c + gamma * sum_s' P(s'|s,a) sum_k p_k V(t+1, s'', b + level k)

In regular RL only the second line exists, with ``c = 0``. The belief states are
enumerated forward from the prior (every state reachable under some policy), layer by layer,
and the values computed backward; see :mod:`arlkit.exact.kernels` for the layout.
"""

from __future__ import annotations

import hashlib
import time
from collections import OrderedDict

import attrs
import numpy as np

from arlkit._numba_cache import first_compile_lock
from arlkit.errors import ConfigError
from arlkit.exact import kernels as K
from arlkit.exact.model import ExactModel, available_memory, budget_message, build_model

__all__ = ["BayesSolution", "ForwardResult", "solve", "solve_cached", "refuse_if_too_large", "BYTES_PER_STATE"]

#: Memory per belief: an int64 key and a float64 value are kept (16 bytes); while the
#: layers are joined the keys exist twice, so the peak is 24 bytes.
BYTES_PER_STATE = 24
_CHUNK = 4_000_000  # candidate keys held at once while enumerating a layer (32 MB)
#: Dense position tables (one int32 per possible key, ``S * rank_space``) are used when they
#: have at most this many entries; otherwise the solver sorts and binary-searches.
DENSE_LIMIT = 32_000_000


@attrs.frozen(eq=False)
class ForwardResult:
    """The exact expectation of the Bayes policy's run on given true reward means.

    Fields:
        expected_return: undiscounted return (earned reward minus c per query), as a run reports it.
        discounted_return: the same discounted by the task's discount (equal when it is 1).
        expected_queries: expected number of queries.
        query_prob: ``[T]`` probability of a query at each step.
    """

    expected_return: float
    discounted_return: float
    expected_queries: float
    query_prob: np.ndarray


@attrs.frozen(eq=False)
class BayesSolution:
    """V* over every reachable belief state of a problem.

    Fields:
        model: the prepared problem (:class:`~arlkit.exact.model.ExactModel`).
        keys: ``[num_states]`` int64 canonical belief keys, layer by layer, sorted per layer.
        offsets: ``[T + 1]`` int64, layer t is ``keys[offsets[t]:offsets[t + 1]]``.
        values: ``[num_states]`` float64, V* of each belief.
        enumerate_s, backward_s: wall time of the two passes.
        enumerate_cpu_s, backward_cpu_s: their CPU time (this process).
    """

    model: ExactModel
    keys: np.ndarray
    offsets: np.ndarray
    values: np.ndarray
    enumerate_s: float
    backward_s: float
    enumerate_cpu_s: float = 0.0
    backward_cpu_s: float = 0.0

    @property
    def num_states(self) -> int:
        return int(self.keys.shape[0])

    @property
    def solve_s(self) -> float:
        return self.enumerate_s + self.backward_s

    @property
    def prior_value(self) -> float:
        """V*(prior): the Bayes-optimal expected (discounted) return from the start."""
        return float(self.values[0])

    def layer_sizes(self) -> np.ndarray:
        """``[T]`` the number of stored beliefs at each step."""
        return np.diff(self.offsets)

    def _counts(self, counts) -> np.ndarray:
        d = self.model.num_counts
        c = np.zeros(d, dtype=np.int64) if counts is None else np.asarray(counts, dtype=np.int64).reshape(-1)
        if c.shape != (d,) or (d and c.min() < 0):
            raise ConfigError(f"counts must be {d} non-negative integers ({self.model.num_levels} per counted pair: "
                              f"successes, failures for Beta-Bernoulli rewards, one per level otherwise)")
        return c

    def q_values(self, t: int, state: int, counts=None) -> np.ndarray:
        """``[2, A]`` exact Q of every (query, action) at the belief ``(t, state, counts)``
        (NaN where unavailable). ``counts`` ``[d]`` in the slot order of ``model.counted``."""
        m = self.model.kernel
        q = np.empty((2, self.model.task.max_actions))
        with first_compile_lock("exact.q_at", K.q_at):
            missing = K.q_at(m, self.keys, self.offsets, self.values, int(t), int(state), self._counts(counts),
                             np.zeros(self.model.num_counts, dtype=np.int64), q)
        if missing:
            raise ConfigError(f"bayes-optimal: the belief at t={t}, state {state}, counts "
                              f"{self._counts(counts).tolist()} is not reachable from the prior")
        return q

    def decision(self, t: int, state: int, counts=None) -> tuple[int, int, float, np.ndarray]:
        """``(i, a, V, q)``: the Bayes decision (row i of ``q``, action a) at the belief, its
        value and the Q table. Ties: no query before query, then the lowest action."""
        q = self.q_values(t, state, counts)
        i, a, v = K.choose(q, int(self.model.task.num_actions[state]))
        return int(i), int(a), float(v), q

    def layer(self, t: int):
        """Every stored belief of step t: ``(states [n], counts [n, d], query [n], action [n],
        values [n])``; counts are canonical, query is the Q-table row (1 in regular RL)."""
        if not 0 <= t < self.model.task.horizon:
            raise ConfigError(f"t must be in 0..{self.model.task.horizon - 1}, got {t}")
        m = self.model.kernel
        query, action, counts = K.layer_decisions(m, self.keys, self.offsets, self.values, int(t),
                                                  self.model.task.max_actions)
        lo, hi = self.offsets[t], self.offsets[t + 1]
        return self.keys[lo:hi] // m.rank_space, counts, query, action, self.values[lo:hi].copy()

    def evaluate(self, true_rewards) -> ForwardResult:
        """The exact expected run of the Bayes policy on the problem whose rewards are
        ``true_rewards``: Bernoulli means ``[S, A]`` (same scales), or the level
        probabilities ``[S, A, K]`` in the order of the task's ``reward_levels`` (same
        structure and transitions either way)."""
        task = self.model.task
        model = self.model
        true = np.asarray(true_rewards, dtype=np.float64)
        S, A, Kl = task.num_states, task.max_actions, model.num_levels
        if true.shape == (S, A) and not task.categorical_rewards:
            if not np.all((true >= 0) & (true <= 1)):
                raise ConfigError("true reward means must be probabilities in [0, 1]")
            expected = task.reward_scale.astype(np.float64) * true
            probs = np.stack([true, 1.0 - true], axis=-1)  # (success, failure): the kernel's order for Beta
            if not model.reversed_levels:
                probs = probs[..., ::-1]
        elif true.shape == (S, A, Kl):
            if not np.all((true >= 0) & (true <= 1)):
                raise ConfigError("true level probabilities must be in [0, 1]")
            expected = (true * task.reward_levels).sum(axis=-1)
            probs = true[..., ::-1] if model.reversed_levels else true
        else:
            want = f"[{S}, {A}, {Kl}]" if task.categorical_rewards else f"[{S}, {A}] (means) or [{S}, {A}, {Kl}]"
            raise ConfigError(f"true rewards must have shape {want}, got {list(true.shape)}")
        ret, dret, nq, qprob, missing = K.forward(model.kernel, self.keys, self.offsets, self.values,
                                                  np.ascontiguousarray(expected),
                                                  np.ascontiguousarray(probs, dtype=np.float64), task.max_actions)
        if missing:
            raise RuntimeError("bayes-optimal: forward evaluation reached a belief that was not enumerated")
        return ForwardResult(float(ret), float(dret), float(nq), qprob)


#: A bound over the budget by at most this factor may be loose (MDPs): the solver then counts
#: the reachable beliefs by enumerating them, and refuses only if they really exceed it.
_TRY_FACTOR = 100


def _dense_entries(model: ExactModel) -> int:
    n = model.kernel.rank_space * model.task.num_states
    return n if n <= DENSE_LIMIT else 0


def _memory_message(model: ExactModel, states: int) -> str | None:
    need = states * BYTES_PER_STATE + 8 * _CHUNK + 5 * _dense_entries(model)
    avail = available_memory()
    if avail is not None and need > avail // 2:
        return (f"bayes-optimal: {states:,} belief states need about {need / 2**20:,.0f} MB, more than half the "
                f"{avail / 2**20:,.0f} MB of memory available; shorten the horizon or lower max_states")
    return None


def refuse_if_too_large(model: ExactModel, max_states: int) -> bool:
    """Raise :class:`ConfigError` (one line, naming the estimate and the budget) if the
    problem's belief-state bound exceeds ``max_states`` and is exact (bandits) or far over,
    or if the states would need more than half the available memory. Returns True if the
    bound is over the budget but may be loose: then the enumeration must stop at the budget."""
    over = model.estimate > max_states
    if over and (model.bound_exact or not model.estimate_complete or model.estimate > _TRY_FACTOR * max_states):
        raise ConfigError(budget_message(model.task, model.estimate, model.estimate_complete, max_states))
    msg = _memory_message(model, min(model.estimate, max_states))
    if msg:
        raise ConfigError(msg)
    return over


def solve(model: ExactModel, *, max_states: int = 5_000_000, dense: bool | None = None) -> BayesSolution:
    """Enumerate the reachable belief states and compute V* by backward induction.
    ``dense``: use position tables (None: when they have at most ``DENSE_LIMIT`` entries)."""
    refuse_if_too_large(model, max_states)
    if dense is None:
        dense = _dense_entries(model) > 0
    m = model.kernel
    task = model.task
    max_out = task.max_actions * (1 + m.num_levels) * max(1, int(m.succ_n.max()))
    started, started_cpu = time.perf_counter(), time.process_time()
    start_key = np.array([m.start_state * m.rank_space], dtype=np.int64)
    layers = [start_key]
    total = 1
    seen = np.zeros(m.rank_space * task.num_states if dense else 0, dtype=np.bool_)
    expand = K.expand_layer_dense if dense else K.expand_layer
    lock = f"exact.{expand.py_func.__name__}"
    for t in range(task.horizon - 1):
        # the first layer is one belief state: a process that waits for another's compile
        # waits for that compile alone (the backward pass runs unlocked: it can take long)
        with first_compile_lock(lock, expand):
            if dense:
                nxt = expand(m, layers[-1], t, seen, max_out)
            else:
                chunk = int(min(_CHUNK, max(64, layers[-1].shape[0] * max_out)))
                nxt = expand(m, layers[-1], t, max(chunk, max_out), max_out)
        total += nxt.shape[0]
        if total > max_states:  # only when the bound was over the budget and not known to be tight
            raise ConfigError(
                f"bayes-optimal: {task.name or 'the problem'} over {task.horizon} steps has more than "
                f"{max_states:,} reachable belief states (enumerated up to step {t + 1}; the bound is "
                f"{model.estimate:,}), over the budget max_states={max_states:,}; shorten the horizon, learn fewer "
                f"reward pairs, or raise max_states")
        layers.append(nxt)
    del seen
    sizes = [layer.shape[0] for layer in layers]
    keys = np.concatenate(layers)
    del layers
    offsets = np.zeros(task.horizon + 1, dtype=np.int64)
    offsets[1:] = np.cumsum(sizes)
    enumerated, enumerated_cpu = time.perf_counter(), time.process_time()
    values = np.zeros(keys.shape[0])
    missing = K.backward(m, keys, offsets, values, task.max_actions, bool(dense))
    if missing:
        raise RuntimeError(f"bayes-optimal: {missing} look-ups failed in the backward pass (a bug)")
    done, done_cpu = time.perf_counter(), time.process_time()
    return BayesSolution(model, keys, offsets, values, enumerated - started, done - enumerated,
                         enumerated_cpu - started_cpu, done_cpu - enumerated_cpu)


# --- the in-process cache ---------------------------------------------------------------------
_CACHE: OrderedDict = OrderedDict()
_CACHE_SIZE = 4


def _cache_key(task, rewards, transitions, reduce) -> str:
    h = hashlib.sha256()
    if hasattr(rewards, "alpha"):  # Beta-Bernoulli
        reward_arrays = (rewards.alpha, rewards.beta, rewards.known, rewards.known_mean, rewards.scale)
    else:  # categorical
        reward_arrays = (b"categorical", rewards.levels, rewards.counts, rewards.known, rewards.known_probs)
    for x in (task.num_actions, task.reward_scale, transitions.known, transitions.known_probs) + reward_arrays:
        h.update(np.ascontiguousarray(x).tobytes())
        h.update(b"|")
    h.update(repr((task.start_state, task.episode_length, task.horizon, float(task.discount),
                   float(task.query_cost), bool(task.regular_rl), bool(reduce))).encode())
    return h.hexdigest()


def solve_cached(task, rewards, transitions, *, reduce: bool = True, max_states: int = 5_000_000) -> BayesSolution:
    """:func:`solve` for ``task`` under the prior ``rewards``/``transitions``, remembered in
    this process (the last few problems), so that repeated runs and draws solve once."""
    key = _cache_key(task, rewards, transitions, reduce)
    hit = _CACHE.get(key)
    if hit is not None and hit.num_states <= max_states:
        _CACHE.move_to_end(key)
        return hit
    model = build_model(task, rewards, transitions, reduce=reduce, budget=max_states)
    solution = solve(model, max_states=max_states)
    _CACHE[key] = solution
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return solution
