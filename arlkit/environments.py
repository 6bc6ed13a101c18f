"""Constructors for the paper's environments (docs/foundation.md has the exact definitions);
problem files (TOML or JSON) are :mod:`arlkit.problem_file`.

Every constructor checks the size of its tables and its number of steps against
:mod:`arlkit.limits` before it allocates anything.
"""

from __future__ import annotations

import numpy as np

from arlkit.errors import ConfigError
from arlkit.limits import check_array, check_steps, episodes_text
from arlkit.problem import ARLProblem

__all__ = ["bandit", "categorical_bandit", "safe_risky", "late_fork", "early_fork", "EARLY_FORK_REWARDS", "double_loop",
           "random_mdp"]

_TABLE = "the transition table [S, A, S]"


def _check_size(owner: str, S: int, A: int, steps: int, how: str) -> None:
    check_array(owner, _TABLE, (S, A, S))
    check_steps(owner, steps, how)


def bandit(p=(0.2, 0.8), trials=30, query_cost=0.5) -> ARLProblem:
    """``k``-armed Bernoulli bandit: one state, one step per episode, ``trials`` episodes."""
    p = np.asarray(p, dtype=np.float64)
    k = p.shape[0]
    _check_size("bandit", 1, k, int(trials), "")
    return ARLProblem(num_actions=[k], transitions=np.ones((1, k, 1)), reward_means=p[None, :],
                      start_state=0, episode_length=1, horizon=int(trials), query_cost=query_cost,
                      transitions_known=True, name="bandit")


def categorical_bandit(levels=(0.0, 0.5, 1.0), probs=((0.0, 1.0, 0.0), (0.5, 0.0, 0.5)), trials=30,
                       query_cost=0.5, prior=None) -> ARLProblem:
    """``k``-armed bandit with categorical rewards: every arm pays one of ``levels`` (``[K]``),
    arm ``a`` with probabilities ``probs[a]`` (``[k, K]``). ``prior`` (``[k, K]`` or ``None``)
    is the agent's default Dirichlet prior per arm."""
    levels = np.asarray(levels, dtype=np.float64)
    probs = np.asarray(probs, dtype=np.float64)
    if probs.ndim != 2 or probs.shape[1] != levels.shape[0]:
        raise ConfigError(f"categorical-bandit: probs must list K = {levels.shape[0]} probabilities per arm "
                          f"(one per level), got shape {list(probs.shape)}")
    k = probs.shape[0]
    _check_size("categorical-bandit", 1, k, int(trials), "")
    return ARLProblem(num_actions=[k], transitions=np.ones((1, k, 1)), reward_levels=levels, reward_probs=probs[None],
                      start_state=0, episode_length=1, horizon=int(trials), query_cost=query_cost,
                      transitions_known=True, reward_prior=None if prior is None else np.asarray(prior)[None],
                      name="categorical-bandit")


def safe_risky(risky=(0.3, 0.6, 0.7), safe=0.5, length=6, episodes=20, transitions_known=True, query_cost=0.5,
               transition_alpha=0.5) -> ARLProblem:
    """A ring of ``n = len(risky)`` states, each with two actions that both move on to the
    next state: action 0 (safe) pays ``safe`` surely, action 1 (risky) pays 1 with
    probability ``risky[s]`` and 0 otherwise. Categorical rewards over the levels
    ``(0, safe, 1)``: the same levels for every pair, so the agent must learn which pairs are
    sure. ``length`` steps per episode from state 0."""
    risky = np.asarray(risky, dtype=np.float64)
    n = risky.shape[0]
    if not 0.0 < safe < 1.0:
        raise ConfigError(f"safe-risky: safe must be a number in (0, 1) (a level between 0 and 1), got {safe!r}")
    _check_size("safe-risky", n, 2, int(length) * int(episodes), episodes_text(episodes, length))
    trans = np.zeros((n, 2, n))
    probs = np.zeros((n, 2, 3))
    for s in range(n):
        trans[s, :, (s + 1) % n] = 1.0
        probs[s, 0] = (0.0, 1.0, 0.0)
        probs[s, 1] = (1.0 - risky[s], 0.0, risky[s])
    return ARLProblem(num_actions=[2] * n, transitions=trans, reward_levels=(0.0, float(safe), 1.0), reward_probs=probs,
                      start_state=0, episode_length=int(length), horizon=int(length) * int(episodes),
                      query_cost=query_cost, transitions_known=transitions_known,
                      suggested_transition_alpha=transition_alpha, name="safe-risky")


def late_fork(n=2, episodes=30, fork_means=(0.0, 1.0), transitions_known=True, query_cost=0.5,
              transition_alpha=0.5) -> ARLProblem:
    """States ``0..n``; states ``0..n-1`` have one unavoidable action; the fork ``n`` has two
    and ends the episode. ``n+1`` steps per episode; only the fork pays."""
    S = n + 1
    _check_size("late-fork", S, 2, S * int(episodes), episodes_text(episodes, S))
    trans = np.zeros((S, 2, S))
    means = np.zeros((S, 2))
    for s in range(n):
        trans[s, 0, s + 1] = 1.0
    trans[n, :, 0] = 1.0  # the episode ends; the reset to 0 replaces this transition
    means[n] = fork_means
    num_actions = [1] * n + [2]
    return ARLProblem(num_actions=num_actions, transitions=trans, reward_means=means, start_state=0,
                      episode_length=S, horizon=S * int(episodes), query_cost=query_cost,
                      transitions_known=transitions_known, suggested_transition_alpha=transition_alpha,
                      name=f"late-fork:n={n}")


#: Early Fork's reward builds: ``paper`` reads the paper's text (Bernoulli rewards on the levels
#: {0, 1}, an episode pays at most 1); ``scaled`` is arlkit's first build (every reward scaled by
#: 1/N), kept so that the records made with it keep their meaning.
EARLY_FORK_REWARDS = ("paper", "scaled")

#: Where ``rewards=paper`` puts each chain's one paying step: ``last`` (the chain's last state,
#: the default), ``first`` (the chain's first state) or ``fork`` (the fork action that enters
#: the chain). The agent's prior is the same for all three (Beta(0.5, 0.5) on every pair), so
#: they are equally likely under it; which one a planner earns most on says where it queries.
EARLY_FORK_PAYS = ("last", "first", "fork")


def early_fork(n=5, episodes=30, transitions_known=True, query_cost=0.5, transition_alpha=0.5, rewards="paper",
               chain_b=0.0, pays="last") -> ARLProblem:
    """The fork is state 0; action 0 enters chain A (states ``1..n-1``), action 1 chain B
    (states ``n..2n-2``); ``n`` steps per episode.

    ``rewards="paper"``: Bernoulli rewards on the levels {0, 1}; one step of each chain pays
    (``pays``: its ``last`` state, its ``first`` state or the ``fork`` action entering it),
    chain A's with mean 1 and chain B's with mean ``chain_b`` (0: nothing), so an episode pays
    at most 1. ``rewards="scaled"``: both fork actions and every chain A step
    mean 1.0, every chain B step 0.5, every reward scaled by ``1/n``."""
    if rewards not in EARLY_FORK_REWARDS:
        raise ConfigError(f"early-fork: rewards must be one of {', '.join(EARLY_FORK_REWARDS)}, got {rewards!r}")
    if not 0.0 <= chain_b <= 1.0:
        raise ConfigError(f"early-fork: chain_b must be a number in [0, 1] (chain B's chance of paying 1), "
                          f"got {chain_b!r}")
    if pays not in EARLY_FORK_PAYS:
        raise ConfigError(f"early-fork: pays must be one of {', '.join(EARLY_FORK_PAYS)}, got {pays!r}")
    if rewards == "scaled" and pays != "last":
        raise ConfigError("early-fork: pays applies to rewards=paper only (rewards=scaled pays at every step)")
    if rewards == "scaled" and chain_b != 0.0:
        raise ConfigError("early-fork: chain_b applies to rewards=paper only (rewards=scaled has chain B pay 0.5/N "
                          "at every step)")
    S = 2 * n - 1
    _check_size("early-fork", S, 2, n * int(episodes), episodes_text(episodes, n))
    trans = np.zeros((S, 2, S))
    means = np.zeros((S, 2))
    num_actions = [2] + [1] * (S - 1)
    chain_a = list(range(1, n))
    chain_b_states = list(range(n, 2 * n - 1))
    trans[0, 0, chain_a[0]] = 1.0
    trans[0, 1, chain_b_states[0]] = 1.0
    for chain in (chain_a, chain_b_states):
        for i, s in enumerate(chain):
            nxt = chain[i + 1] if i + 1 < len(chain) else 0
            trans[s, 0, nxt] = 1.0
    if rewards == "scaled":
        means[0] = (1.0, 1.0)
        means[chain_a, 0] = 1.0
        means[chain_b_states, 0] = 0.5
        scale = np.full((S, 2), 1.0 / n)
        name = f"early-fork:n={n},rewards=scaled"
    else:
        if pays == "fork":
            means[0] = (1.0, float(chain_b))
        else:
            at = -1 if pays == "last" else 0
            means[chain_a[at], 0] = 1.0
            means[chain_b_states[at], 0] = float(chain_b)
        scale = np.ones((S, 2))
        name = f"early-fork:n={n}" + (f",chain_b={chain_b}" if chain_b else "") + (f",pays={pays}" if pays != "last" else "")
    return ARLProblem(num_actions=num_actions, transitions=trans, reward_means=means, reward_scale=scale,
                      start_state=0, episode_length=n, horizon=n * int(episodes), query_cost=query_cost,
                      transitions_known=transitions_known, suggested_transition_alpha=transition_alpha,
                      name=name)


def double_loop(length=4, steps=1000, discount=0.95) -> ARLProblem:
    """Dearden's Double-Loop: ``2L+1`` states, 2 actions, deterministic, continuing, regular RL.
    Loop A (``1..L``) pays 1 on returning to 0; loop B (``L+1..2L``) pays 2 but any action 0
    inside it drops back to 0 for nothing."""
    L = length
    S = 2 * L + 1
    _check_size("double-loop", S, 2, int(steps), "")
    trans = np.zeros((S, 2, S))
    means = np.zeros((S, 2))
    scale = np.ones((S, 2))
    trans[0, 0, 1] = 1.0
    trans[0, 1, L + 1] = 1.0
    for s in range(1, L + 1):  # loop A: any action moves on
        nxt = s + 1 if s < L else 0
        trans[s, :, nxt] = 1.0
    means[L, :] = 1.0
    for s in range(L + 1, 2 * L + 1):  # loop B: action 0 back to 0, action 1 moves on
        trans[s, 0, 0] = 1.0
        trans[s, 1, s + 1 if s < 2 * L else 0] = 1.0
    means[2 * L, 1] = 1.0
    scale[2 * L, 1] = 2.0
    return ARLProblem(num_actions=[2] * S, transitions=trans, reward_means=means, reward_scale=scale,
                      start_state=0, episode_length=None, horizon=int(steps), discount=discount,
                      query_cost=0.0, regular_rl=True, rewards_known=True, transitions_known=False,
                      suggested_transition_alpha=1.0 / S, name=f"double-loop:l={L}")


def random_mdp(seed=0, states=5, actions=3, steps=100, reward_alpha=0.5, transition_alpha=0.2,
               transitions_known=False, query_cost=0.5, levels=None) -> ARLProblem:
    """An MDP drawn from the generating prior: Bernoulli means ~ Beta(0.5, 0.5), rows ~
    Dirichlet(0.2); one episode of ``steps`` steps from state 0. Seeded by ``seed``. The
    generating prior is also the agent's default prior (``reward_prior``,
    ``suggested_transition_alpha``).

    With ``levels`` (``[K]``) the rewards are categorical instead: each pair's level
    probabilities ~ Dirichlet(``reward_alpha``), drawn after the transitions (so the
    transitions of a seed are those of its Bernoulli MDP)."""
    _check_size("random-mdp", states, actions, int(steps), "")
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EED]))
    means = rng.beta(reward_alpha, reward_alpha, size=(states, actions))
    g = rng.gamma(transition_alpha, size=(states, actions, states))
    g[g.sum(-1) == 0] = 1.0  # an all-underflow row (vanishingly rare) becomes uniform
    trans = g / g.sum(-1, keepdims=True)
    reward = {"reward_means": means}
    K = 2
    if levels is not None:
        K = len(levels)
        check_array("random-mdp", "the reward levels [S, A, K]", (states, actions, K))
        w = rng.gamma(reward_alpha, size=(states, actions, K))
        w[w.sum(-1) == 0] = 1.0
        reward = {"reward_levels": np.asarray(levels, dtype=np.float64), "reward_probs": w / w.sum(-1, keepdims=True)}
    return ARLProblem(num_actions=[actions] * states, transitions=trans, start_state=0,
                      episode_length=int(steps), horizon=int(steps), query_cost=query_cost,
                      transitions_known=transitions_known, suggested_transition_alpha=transition_alpha,
                      reward_prior=np.full((states, actions, K), float(reward_alpha)),
                      name=f"random-mdp:seed={seed}", **reward)
