"""A discrete Gymnasium environment that exposes its model as a tabular ARL problem.

``unwrapped.P[s][a]`` lists ``(probability, next_state, reward, terminated)`` (the toy-text
convention: FrozenLake, CliffWalking, Taxi). :func:`problem_from_gym` turns it into an
:class:`~arlkit.ARLProblem` with these choices (docs/gym.md says what is exact):

* **fixed-length episodes**: an episode lasts the environment's time limit
  (``spec.max_episode_steps``, or ``episode_length``); a terminating transition leads to an
  extra **absorbing state** ``T = nS`` (one action, reward 0) where the episode sits until
  its length is up, so every episode has the same length, as arlkit's do;
* **the start**: a point-mass initial distribution (``unwrapped.initial_state_distrib``) is
  the start state; any other (Taxi's 300 start states) gets an extra **start state**
  ``D = nS + 1`` whose one action (reward 0) draws the first state, one step longer per
  episode;
* **rewards**: the distinct rewards of ``P`` are the levels. ``{0, x}`` with ``x > 0``
  (FrozenLake) gives Bernoulli rewards of scale ``x``; anything else categorical rewards
  over the sorted levels (Taxi: ``-10, -1, 20``). A pair's level probabilities are the
  marginal over its next states: where the reward depends on the next state (FrozenLake's
  goal) the reward and the next state are drawn independently, which keeps every expected
  return exact but not the joint law of the pair.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from arlkit.errors import ConfigError
from arlkit.limits import check_array, check_steps, episodes_text
from arlkit.problem import ARLProblem
from arlkit.trust import check_gym_id

__all__ = ["problem_from_gym", "make_gym_env"]

_TOL = 1e-6


def make_gym_env(env_id: str, make_kwargs: dict[str, Any] | None = None) -> gymnasium.Env:
    """``gymnasium.make(env_id, **make_kwargs)``, any failure as one :class:`ConfigError` line;
    an id naming a module to import is refused (:func:`arlkit.trust.check_gym_id`)."""
    check_gym_id(env_id)
    try:
        return gymnasium.make(env_id, **(make_kwargs or {}))
    except KeyboardInterrupt:
        raise
    except Exception as err:  # gymnasium's NameNotFound, a TypeError for a bad keyword, ...
        reason = " ".join(str(err).split()) or type(err).__name__
        raise ConfigError(f"gym: cannot make {env_id!r}: {type(err).__name__}: {reason[:300]}") from None


def _space_text(space) -> str:
    if isinstance(space, spaces.Box):
        return f"Box of shape {space.shape} ({space.dtype}, continuous)"
    text = str(space)
    return text if len(text) <= 80 else text[:77] + "..."


def _discrete(space, what: str, who: str) -> int:
    if not isinstance(space, spaces.Discrete):
        raise ConfigError(f"gym: {who} has the {what} space {_space_text(space)}, not a Discrete one; arlkit needs "
                          f"discrete observations and actions (a tabular problem)")
    if int(space.start) != 0:
        raise ConfigError(f"gym: {who}: the {what} space {space} starts at {int(space.start)}; arlkit needs it to "
                          f"start at 0")
    return int(space.n)


def _model(unwrapped, who: str, nS: int, nA: int):
    P = getattr(unwrapped, "P", None)
    if not isinstance(P, dict):
        raise ConfigError(f"gym: {who} exposes no tabular model: arlkit reads unwrapped.P[s][a] = [(probability, "
                          f"next_state, reward, terminated), ...] (FrozenLake, CliffWalking, Taxi have one)")
    for s in range(nS):
        row = P.get(s)
        if not isinstance(row, dict) or any(a not in row for a in range(nA)):
            raise ConfigError(f"gym: {who}: unwrapped.P[{s}] must list every action 0..{nA - 1}")
    return P


def _outcomes(P, s: int, a: int, nS: int, who: str):
    for entry in P[s][a]:
        try:
            p, ns, r, done = entry[:4]
            p, ns, r, done = float(p), int(ns), float(r), bool(done)
        except (TypeError, ValueError):
            raise ConfigError(f"gym: {who}: unwrapped.P[{s}][{a}] holds {entry!r}, not (probability, next_state, "
                              f"reward, terminated)") from None
        if not (0.0 <= p <= 1.0) or not 0 <= ns < nS or not np.isfinite(r):
            raise ConfigError(f"gym: {who}: unwrapped.P[{s}][{a}] holds {entry!r}: the probability must be in [0, 1], "
                              f"the next state in 0..{nS - 1} and the reward finite")
        yield p, ns, r, done


def problem_from_gym(env: gymnasium.Env | str, *, episodes: int = 30, episode_length: int | None = None,
                     transitions_known: bool = True, transition_alpha: float | None = None,
                     rewards_known: bool = False, query_cost: float = 0.5,
                     make_kwargs: dict[str, Any] | None = None, name: str | None = None) -> ARLProblem:
    """The tabular ARL problem of a Gymnasium environment (an instance, or an id to make with
    ``make_kwargs``), over ``episodes`` episodes (module docstring for the construction).

    ``episode_length`` (``None``: the environment's time limit) counts the environment's steps;
    with an extra start state each arlkit episode is one step longer. ``transition_alpha``
    (``None``: ``1 / S``) is the agent's default Dirichlet prior when ``transitions_known`` is
    false. Returns an :class:`~arlkit.ARLProblem` named ``gym:id=...``.
    """
    env_id = env if isinstance(env, str) else (env.spec.id if env.spec is not None else type(env.unwrapped).__name__)
    if isinstance(env, str):
        env = make_gym_env(env, make_kwargs)
    who = env_id
    nS = _discrete(env.observation_space, "observation", who)
    nA = _discrete(env.action_space, "action", who)
    unwrapped = env.unwrapped
    P = _model(unwrapped, who, nS, nA)
    isd = getattr(unwrapped, "initial_state_distrib", None)
    if isd is None:
        raise ConfigError(f"gym: {who} exposes no initial state distribution (unwrapped.initial_state_distrib), "
                          f"which arlkit needs with unwrapped.P to build the problem")
    isd = np.asarray(isd, dtype=np.float64).ravel()
    if isd.shape != (nS,) or not np.all(np.isfinite(isd)) or isd.min() < 0 or abs(isd.sum() - 1) > _TOL:
        raise ConfigError(f"gym: {who}: unwrapped.initial_state_distrib must be {nS} probabilities summing to 1")
    if episode_length is None:
        episode_length = env.spec.max_episode_steps if env.spec is not None else None
        if episode_length is None:
            raise ConfigError(f"gym: {who} has no time limit (spec.max_episode_steps); give the episode length: "
                              f"gym:id={who},episode_length=N")
    episode_length = int(episode_length)
    starts = np.flatnonzero(isd > 0)
    with_start = starts.size > 1
    T = nS  # the absorbing state after a terminating transition
    D = nS + 1  # the start state that draws the first state (only when there are several)
    S = nS + 1 + int(with_start)
    L = episode_length + int(with_start)
    check_array(f"gym:id={who}", "the transition table [S, A, S]", (S, nA, S))
    check_steps(f"gym:id={who}", int(episodes) * L, episodes_text(episodes, L))

    outcomes = [[list(_outcomes(P, s, a, nS, who)) for a in range(nA)] for s in range(nS)]
    levels = sorted({r for row in outcomes for out in row for _, _, r, _ in out})
    bernoulli = len(levels) <= 2 and levels[0] >= 0 and (len(levels) == 1 or levels[0] == 0.0)
    index = {r: k for k, r in enumerate(levels)}
    trans = np.zeros((S, nA, S))
    probs = np.zeros((S, nA, len(levels)))
    for s in range(nS):
        for a in range(nA):
            for p, ns, r, done in outcomes[s][a]:
                trans[s, a, T if done else ns] += p
                probs[s, a, index[r]] += p
            total = trans[s, a].sum()
            if abs(total - 1.0) > _TOL:
                raise ConfigError(f"gym: {who}: the probabilities of unwrapped.P[{s}][{a}] sum to {total:.9g}, not 1")
            trans[s, a] /= total
            probs[s, a] /= total
    trans[T, 0, T] = 1.0
    if with_start:
        trans[D, 0, :nS] = isd
    num_actions = [nA] * nS + [1] * (S - nS)
    start = D if with_start else int(starts[0])
    if bernoulli:
        top = levels[-1]
        scale = np.zeros((S, nA))
        scale[:nS] = top
        means = probs[:, :, -1] if top > 0 else np.zeros((S, nA))
        means = np.where(np.arange(S)[:, None] < nS, means, 0.0)
        reward = {"reward_means": means, "reward_scale": scale}
    else:
        level_table = np.zeros((S, nA, len(levels)))
        level_table[:nS] = levels  # the extra states pay 0 whatever is drawn (all their levels are 0)
        probs[nS:, :, 0] = 1.0
        reward = {"reward_levels": level_table, "reward_probs": probs}
    alpha = 1.0 / S if transition_alpha is None else float(transition_alpha)
    return ARLProblem(num_actions=num_actions, transitions=trans, start_state=start, episode_length=L,
                      horizon=int(episodes) * L, query_cost=query_cost, transitions_known=transitions_known,
                      rewards_known=rewards_known, suggested_transition_alpha=alpha,
                      name=name or f"gym:id={who}", **reward)
