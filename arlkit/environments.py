"""Constructors for the paper's environments (docs/foundation.md has the exact definitions), and
problem files (TOML or JSON) read through :class:`ProblemFile`.

Every constructor checks the size of its tables and its number of steps against
:mod:`arlkit.limits` before it allocates anything.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import attrs
import numpy as np

from arlkit.errors import ConfigError
from arlkit.inputs import open_input
from arlkit.limits import (MAX_MAGNITUDE, MAX_PROBLEM_FILE_BYTES, MAX_PSEUDO_COUNT, MAX_STEPS, check_array,
                           check_steps, episodes_text)
from arlkit.params import REQUIRED, param
from arlkit.problem import ARLProblem
from arlkit.spec import config_from_data

__all__ = ["bandit", "categorical_bandit", "safe_risky", "late_fork", "early_fork", "EARLY_FORK_REWARDS", "double_loop", "random_mdp", "load_problem", "ProblemFile"]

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


def _pad(rows, num_actions, fill, field):
    """Pad each state's per-action list to ``A`` entries; a state must list one entry per
    available action (``num_actions[s]``), or ``A`` entries (the extra ones are ignored)."""
    if len(rows) != len(num_actions):
        raise ConfigError(f"file: {field} must be a list with one entry per state ({len(num_actions)} states), "
                          f"got {len(rows)}")
    width = max(num_actions)
    out = []
    for s, row in enumerate(rows):
        if len(row) not in (num_actions[s], width):
            raise ConfigError(f"file: {field}[{s}] must list one entry per action of state {s} "
                              f"(num_actions[{s}] = {num_actions[s]}), got {len(row)}")
        out.append(list(row) + [fill] * (width - len(row)))
    return out


def _file_param(*args, **kwargs):
    return param(*args, written_in="file", **kwargs)


@attrs.frozen
class ProblemFile:
    """The fields of a problem file (TOML or JSON), validated like every config, by
    :func:`arlkit.param` (format in docs/foundation.md#problem-files-toml-or-json).

    Fields (default):
        num_actions: one integer >= 1 per state (required).
        transitions: ``transitions[s][a]`` lists the ``S`` probabilities ``P(. | s, a)`` (required).
        reward_means: ``reward_means[s][a]``, the Bernoulli mean, in [0, 1] (required for
            Bernoulli rewards).
        reward_scale: ``reward_scale[s][a]`` in [0, ``MAX_MAGNITUDE``] (1 everywhere).
        reward_levels: categorical rewards instead: the ``K`` values any pair's reward can take
            (distinct, at most ``MAX_MAGNITUDE`` in size), with
        reward_probs: ``reward_probs[s][a]`` lists the ``K`` probabilities of the levels.
        reward_prior: ``reward_prior[s][a]`` lists the ``K`` Dirichlet concentrations an agent
            uses by default (categorical rewards; 0.5 where not given).
        start_state: the state every episode starts in (0).
        episode_length: steps per episode (none: one continuing episode).
        episodes, steps: the number of episodes (needs ``episode_length``) or of steps; at
            most one (one episode, or 1 step).
        discount: the planning discount, in (0, 1] (1.0).
        query_cost: ``c``, in [0, ``MAX_MAGNITUDE``] (0.5).
        regular_rl, transitions_known, rewards_known: (false).
        transition_prior_alpha: the symmetric Dirichlet prior an agent uses by default for
            unknown transitions (0.5).
        reward_prior_alpha, reward_prior_beta: ``[s][a]``, the Beta prior an agent uses by
            default for each pair's reward mean (pseudo-counts of successes and failures,
            each > 0; 0.5 where not given).
        transition_prior: ``[s][a]`` lists the ``S`` Dirichlet pseudo-counts of the row
            ``(s, a)``, the prior an agent uses by default (instead of
            ``transition_prior_alpha``; give one or the other).
        name: the problem's name (the file's stem).

    Per-state lists list one entry per available action of the state (``num_actions[s]``),
    or ``A`` entries of which the extra ones are ignored.
    """

    component_name = "file"  # names the fields in error messages; not a registered component

    num_actions: tuple = _file_param(REQUIRED, "one integer >= 1 per state", kind="ints", ge=1)
    transitions: tuple = _file_param(REQUIRED, "transitions[s][a] = the S probabilities P(. | s, a)",
                                     kind="floats3")
    reward_means: tuple | None = _file_param(None, "reward_means[s][a] in [0, 1] (Bernoulli rewards)", kind="floats2",
                                             optional=True)
    reward_scale: tuple | None = _file_param(None, "reward_scale[s][a] (1 everywhere)", kind="floats2", ge=0.0,
                                             le=MAX_MAGNITUDE, optional=True)
    start_state: int = _file_param(0, "the state every episode starts in", ge=0)
    episode_length: int | None = _file_param(None, "steps per episode (none: one continuing episode)", kind=int,
                                             ge=1, le=MAX_STEPS, optional=True)
    episodes: int | None = _file_param(None, "number of episodes", kind=int, ge=1, le=MAX_STEPS, optional=True)
    steps: int | None = _file_param(None, "number of steps", kind=int, ge=1, le=MAX_STEPS, optional=True)
    discount: float = _file_param(1.0, "the planning discount", gt=0.0, le=1.0)
    query_cost: float = _file_param(0.5, "the query cost c", ge=0.0, le=MAX_MAGNITUDE)
    regular_rl: bool = _file_param(False, "rewards always observed, no query decision")
    transitions_known: bool = _file_param(False, "the agent is told the transitions")
    rewards_known: bool = _file_param(False, "the agent is told the reward means")
    transition_prior_alpha: float | None = _file_param(None, "the symmetric Dirichlet prior an agent uses for "
                                                             "unknown transitions (0.5)", kind=float, gt=0.0,
                                                       le=MAX_PSEUDO_COUNT, optional=True)
    reward_prior_alpha: tuple | None = _file_param(None, "reward_prior_alpha[s][a]: the Beta prior's successes "
                                                         "(0.5)", kind="floats2", gt=0.0, le=MAX_PSEUDO_COUNT,
                                                   optional=True)
    reward_prior_beta: tuple | None = _file_param(None, "reward_prior_beta[s][a]: the Beta prior's failures (0.5)",
                                                  kind="floats2", gt=0.0, le=MAX_PSEUDO_COUNT, optional=True)
    transition_prior: tuple | None = _file_param(None, "transition_prior[s][a] = the S Dirichlet pseudo-counts "
                                                       "of row (s, a)", kind="floats3", gt=0.0,
                                                 le=MAX_PSEUDO_COUNT, optional=True)
    name: str | None = _file_param(None, "the problem's name (the file's stem)", kind=str, optional=True)
    reward_levels: tuple | None = _file_param(None, "categorical rewards: the K values a reward can take",
                                              kind="floats", optional=True)
    reward_probs: tuple | None = _file_param(None, "reward_probs[s][a] = the K probabilities of the levels",
                                             kind="floats3", optional=True)
    reward_prior: tuple | None = _file_param(None, "reward_prior[s][a] = the K Dirichlet concentrations (0.5)",
                                             kind="floats3", gt=0.0, le=MAX_PSEUDO_COUNT, optional=True)

    def __attrs_post_init__(self):
        # Before anything is padded or copied: a 90-byte file may ask for a huge table.
        check_array("file", _TABLE, (len(self.num_actions), max(self.num_actions), len(self.num_actions)))
        if self.episodes is not None and self.steps is not None:
            raise ConfigError("file: give episodes or steps, not both")
        if self.episodes is not None and self.episode_length is None:
            raise ConfigError("file: episodes needs episode_length")
        if self.episodes is not None:
            check_steps("file", self.horizon, episodes_text(self.episodes, self.episode_length))
        categorical = self.reward_levels is not None or self.reward_probs is not None
        if categorical:
            if self.reward_levels is None or self.reward_probs is None:
                raise ConfigError("file: categorical rewards need both reward_levels and reward_probs")
            check_array("file", "the reward levels [S, A, K]",
                        (len(self.num_actions), max(self.num_actions), len(self.reward_levels)))
            extra = [k for k in ("reward_means", "reward_scale", "reward_prior_alpha", "reward_prior_beta")
                     if getattr(self, k) is not None]
            if extra:
                raise ConfigError(f"file: {extra[0]} is for Bernoulli rewards; with reward_levels give reward_probs "
                                  f"(and reward_prior)")
        else:
            if self.reward_means is None:
                raise ConfigError("file: give reward_means (Bernoulli rewards) or reward_levels and reward_probs "
                                  "(categorical rewards)")
            if self.reward_prior is not None:
                raise ConfigError("file: reward_prior is for categorical rewards (reward_levels); for Bernoulli "
                                  "rewards give reward_prior_alpha and reward_prior_beta")
        if self.transition_prior is not None and self.transition_prior_alpha is not None:
            raise ConfigError("file: give transition_prior (per row) or transition_prior_alpha (every row), not both")

    @property
    def horizon(self) -> int:
        if self.episodes is not None:
            return self.episodes * self.episode_length
        return self.steps if self.steps is not None else (self.episode_length or 1)

    def _per_level(self, table, key: str, fill: list) -> list:
        """``table[s][a]`` (a list of ``K`` numbers per pair) padded to ``[S, A, K]``."""
        K = len(self.reward_levels)
        for s, per_action in enumerate(table):
            for a, row in enumerate(per_action):
                if len(row) != K:
                    raise ConfigError(f"file: {key}[{s}][{a}] must list K = {K} values, one per reward level, "
                                      f"got {len(row)}")
        return _pad(table, list(self.num_actions), fill, key)

    def problem(self, default_name: str = "file") -> ARLProblem:
        na = list(self.num_actions)
        S = len(na)
        for s, per_action in enumerate(self.transitions):
            for a, row in enumerate(per_action):
                if len(row) != S:
                    raise ConfigError(f"file: transitions[{s}][{a}] must list S = {S} probabilities, got {len(row)}")
        means = scale = levels = probs = reward_prior = None
        if self.reward_levels is not None:
            K = len(self.reward_levels)
            levels = np.array(self.reward_levels, dtype=np.float64)
            probs = np.array(self._per_level(self.reward_probs, "reward_probs", [1.0] + [0.0] * (K - 1)),
                             dtype=np.float64)
            if self.reward_prior is not None:
                reward_prior = np.array(self._per_level(self.reward_prior, "reward_prior", [1.0] * K),
                                        dtype=np.float64)
        else:
            means = np.array(_pad(self.reward_means, na, 0.0, "reward_means"), dtype=np.float64)
        if self.reward_scale is not None:
            scale = np.array(_pad(self.reward_scale, na, 1.0, "reward_scale"), dtype=np.float64)
        trans = np.array(_pad(self.transitions, na, [1.0] + [0.0] * (S - 1), "transitions"), dtype=np.float64)
        if self.reward_prior_alpha is not None or self.reward_prior_beta is not None:
            tables = [np.full(means.shape, 0.5) if t is None else np.array(_pad(t, na, 1.0, key), dtype=np.float64)
                      for key, t in (("reward_prior_beta", self.reward_prior_beta),
                                     ("reward_prior_alpha", self.reward_prior_alpha))]
            reward_prior = np.stack(tables, axis=-1)  # the levels (0, scale): (failures, successes)
        transition_prior = None
        if self.transition_prior is not None:
            for s, per_action in enumerate(self.transition_prior):
                for a, row in enumerate(per_action):
                    if len(row) != S:
                        raise ConfigError(f"file: transition_prior[{s}][{a}] must list S = {S} pseudo-counts, "
                                          f"got {len(row)}")
            transition_prior = np.array(_pad(self.transition_prior, na, [1.0] * S, "transition_prior"),
                                        dtype=np.float64)
        alpha = 0.5 if self.transition_prior_alpha is None else self.transition_prior_alpha
        return ARLProblem(num_actions=na, transitions=trans, reward_means=means, reward_scale=scale,
                          start_state=self.start_state, episode_length=self.episode_length, horizon=self.horizon,
                          discount=self.discount, query_cost=self.query_cost, regular_rl=self.regular_rl,
                          transitions_known=self.transitions_known, rewards_known=self.rewards_known,
                          suggested_transition_alpha=alpha, reward_prior=reward_prior,
                          transition_prior=transition_prior, reward_levels=levels, reward_probs=probs,
                          name=default_name if self.name is None else self.name)


def _unique_keys(pairs):
    """A JSON object, refusing a key given twice (``json`` would keep the last silently)."""
    out = {}
    for key, value in pairs:
        if key in out:
            raise ConfigError(f"key {key!r} is given twice in one object")
        out[key] = value
    return out


def _read_text(path: Path) -> str:
    name = path.name if path.name.isprintable() else repr(path.name)
    try:
        if not path.exists():
            raise ConfigError(f"file: no such file {str(path)!r}")
        if not path.is_file():
            raise ConfigError(f"file: {str(path)!r} is not a regular file")
        with open_input(path, "file:") as f:  # also when it became a FIFO since the check
            raw = f.read(MAX_PROBLEM_FILE_BYTES + 1)
    except (OSError, ValueError) as err:
        if isinstance(err, ConfigError):
            raise
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise ConfigError(f"file: cannot read {str(path)!r}: {reason}") from None
    if len(raw) > MAX_PROBLEM_FILE_BYTES:
        raise ConfigError(f"file: {name} is larger than {MAX_PROBLEM_FILE_BYTES // 2**20} MiB, the most arlkit "
                          f"reads (arlkit.limits.MAX_PROBLEM_FILE_BYTES; parsing takes up to 20 times a file's size)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(f"file: {name} is not UTF-8 text (byte {err.start} is {raw[err.start]:#04x})") from None


def load_problem(path: str | Path) -> ARLProblem:
    """Load a tabular ARL problem from a TOML or JSON file (format: :class:`ProblemFile`)."""
    if not str(path):
        raise ConfigError("file: give the problem file's path: file:path=PROBLEM.toml")
    path = Path(path)
    text = _read_text(path)
    kind = "TOML" if path.suffix.lower() == ".toml" else "JSON"
    name = path.name if path.name.isprintable() else repr(path.name)  # the error stays one line
    try:
        data = tomllib.loads(text) if kind == "TOML" else json.loads(text, object_pairs_hook=_unique_keys)
    except ConfigError as err:
        raise ConfigError(f"file: {name} is not valid {kind}: {err}") from None
    except RecursionError:
        raise ConfigError(f"file: {name} is nested too deeply to read as {kind}") from None
    except ValueError as err:  # the decoders' errors, and Python's limit on digits in an integer
        reason = ("a number has more than 4300 digits" if "integer string conversion" in str(err)
                  else str(err).splitlines()[0] if str(err) else type(err).__name__)
        raise ConfigError(f"file: {name} is not valid {kind}: {reason}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"file: {name} must hold one object (a table of fields)")
    try:
        return config_from_data(ProblemFile, data, owner="file").problem(default_name=path.stem)
    except ConfigError as err:
        raise ConfigError(f"file: {name}: {str(err).removeprefix('file: ')}") from None
