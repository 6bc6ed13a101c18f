"""Constructors for the paper's environments (see the README for the exact definitions)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np

from arlkit.errors import ConfigError
from arlkit.problem import ARLProblem

__all__ = ["bandit", "late_fork", "early_fork", "double_loop", "random_mdp", "load_problem"]


def bandit(p=(0.2, 0.8), trials=30, query_cost=0.5) -> ARLProblem:
    """``k``-armed Bernoulli bandit: one state, one step per episode, ``trials`` episodes."""
    p = np.asarray(p, dtype=np.float64)
    k = p.shape[0]
    return ARLProblem(num_actions=[k], transitions=np.ones((1, k, 1)), reward_means=p[None, :],
                      start_state=0, episode_length=1, horizon=int(trials), query_cost=query_cost,
                      transitions_known=True, name="bandit")


def late_fork(n=2, episodes=30, fork_means=(0.0, 1.0), transitions_known=True, query_cost=0.5,
              transition_alpha=0.5) -> ARLProblem:
    """States ``0..n``; states ``0..n-1`` have one unavoidable action; the fork ``n`` has two
    and ends the episode. ``n+1`` steps per episode; only the fork pays."""
    S = n + 1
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


def early_fork(n=5, episodes=30, transitions_known=True, query_cost=0.5, transition_alpha=0.5) -> ARLProblem:
    """The fork is state 0; action 0 enters chain A (states ``1..n-1``, means 1.0), action 1
    chain B (states ``n..2n-2``, means 0.5). ``n`` steps per episode; rewards scaled by ``1/n``."""
    S = 2 * n - 1
    trans = np.zeros((S, 2, S))
    means = np.zeros((S, 2))
    num_actions = [2] + [1] * (S - 1)
    chain_a = list(range(1, n))
    chain_b = list(range(n, 2 * n - 1))
    means[0] = (1.0, 1.0)
    trans[0, 0, chain_a[0]] = 1.0
    trans[0, 1, chain_b[0]] = 1.0
    for chain, mean in ((chain_a, 1.0), (chain_b, 0.5)):
        for i, s in enumerate(chain):
            means[s, 0] = mean
            nxt = chain[i + 1] if i + 1 < len(chain) else 0
            trans[s, 0, nxt] = 1.0
    scale = np.full((S, 2), 1.0 / n)
    return ARLProblem(num_actions=num_actions, transitions=trans, reward_means=means, reward_scale=scale,
                      start_state=0, episode_length=n, horizon=n * int(episodes), query_cost=query_cost,
                      transitions_known=transitions_known, suggested_transition_alpha=transition_alpha,
                      name=f"early-fork:n={n}")


def double_loop(length=4, steps=1000, discount=0.95) -> ARLProblem:
    """Dearden's Double-Loop: ``2L+1`` states, 2 actions, deterministic, continuing, regular RL.
    Loop A (``1..L``) pays 1 on returning to 0; loop B (``L+1..2L``) pays 2 but any action 0
    inside it drops back to 0 for nothing."""
    L = length
    S = 2 * L + 1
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
               transitions_known=False, query_cost=0.5) -> ARLProblem:
    """An MDP drawn from the generating prior: Bernoulli means ~ Beta(0.5, 0.5), rows ~
    Dirichlet(0.2); one episode of ``steps`` steps from state 0. Seeded by ``seed``."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EED]))
    means = rng.beta(reward_alpha, reward_alpha, size=(states, actions))
    g = rng.gamma(transition_alpha, size=(states, actions, states))
    g[g.sum(-1) == 0] = 1.0  # an all-underflow row (vanishingly rare) becomes uniform
    trans = g / g.sum(-1, keepdims=True)
    return ARLProblem(num_actions=[actions] * states, transitions=trans, reward_means=means, start_state=0,
                      episode_length=int(steps), horizon=int(steps), query_cost=query_cost,
                      transitions_known=transitions_known, suggested_transition_alpha=transition_alpha,
                      name=f"random-mdp:seed={seed}")


def _pad(rows, num_actions, fill, field):
    """Pad each state's per-action list to ``A`` entries; a state must list one entry per
    available action (``num_actions[s]``), or ``A`` entries (the extra ones are ignored)."""
    if not isinstance(rows, list) or len(rows) != len(num_actions):
        raise ConfigError(f"file: {field} must be a list with one entry per state ({len(num_actions)} states)")
    width = max(num_actions)
    out = []
    for s, row in enumerate(rows):
        if not isinstance(row, list) or len(row) not in (num_actions[s], width):
            got = len(row) if isinstance(row, list) else type(row).__name__
            raise ConfigError(f"file: {field}[{s}] must list one entry per action of state {s} "
                              f"(num_actions[{s}] = {num_actions[s]}), got {got}")
        out.append(list(row) + [fill] * (width - len(row)))
    return out


def _file_value(data, key, default, kind):
    """A scalar field of a problem file, type-checked (``kind``: int, float or bool)."""
    if key not in data:
        return default
    v = data[key]
    ok = {int: isinstance(v, int) and not isinstance(v, bool),
          float: isinstance(v, (int, float)) and not isinstance(v, bool),
          bool: isinstance(v, bool),
          str: isinstance(v, str)}[kind]
    if not ok:
        noun = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}[kind]
        raise ConfigError(f"file: {key} must be {noun}, got {v!r}")
    return float(v) if kind is float else v


def load_problem(path: str | Path) -> ARLProblem:
    """Load a tabular ARL problem from a TOML or JSON file (format in the README)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"file: no such file {str(path)!r}")
    try:
        text = path.read_text()
        data = tomllib.loads(text) if path.suffix.lower() == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError) as err:
        kind = "TOML" if path.suffix.lower() == ".toml" else "JSON"
        raise ConfigError(f"file: {path.name} is not valid {kind}: {err}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"file: {path.name} must hold one object (a table of fields)")
    known = {"name", "num_actions", "transitions", "reward_means", "reward_scale", "start_state",
             "episode_length", "episodes", "steps", "discount", "query_cost", "regular_rl",
             "transitions_known", "rewards_known", "transition_prior_alpha"}
    unknown = set(data) - known
    if unknown:
        raise ConfigError(f"file: unknown field(s) {sorted(unknown)}; allowed: {sorted(known)}")
    for required in ("num_actions", "transitions", "reward_means"):
        if required not in data:
            raise ConfigError(f"file: missing required field {required!r}")
    num_actions = data["num_actions"]
    if (not isinstance(num_actions, list) or not num_actions
            or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in num_actions)):
        raise ConfigError(f"file: num_actions must be a list with one integer >= 1 per state, got {num_actions!r}")
    S = len(num_actions)
    try:
        means = np.array(_pad(data["reward_means"], num_actions, 0.0, "reward_means"), dtype=np.float64)
        scale = None
        if "reward_scale" in data:
            scale = np.array(_pad(data["reward_scale"], num_actions, 1.0, "reward_scale"), dtype=np.float64)
        trans = np.array(_pad(data["transitions"], num_actions, [1.0] + [0.0] * (S - 1), "transitions"),
                         dtype=np.float64)
    except (TypeError, ValueError) as err:
        if isinstance(err, ConfigError):
            raise
        raise ConfigError(f"file: arrays have the wrong shape or type: {err}") from None
    L = _file_value(data, "episode_length", None, int)
    if "episodes" in data and "steps" in data:
        raise ConfigError("file: give episodes or steps, not both")
    if "episodes" in data:
        if L is None:
            raise ConfigError("file: episodes needs episode_length")
        horizon = _file_value(data, "episodes", None, int) * L
    else:
        horizon = _file_value(data, "steps", L or 1, int)
    fields = dict(start_state=_file_value(data, "start_state", 0, int), episode_length=L, horizon=horizon,
                  discount=_file_value(data, "discount", 1.0, float),
                  query_cost=_file_value(data, "query_cost", 0.5, float),
                  regular_rl=_file_value(data, "regular_rl", False, bool),
                  transitions_known=_file_value(data, "transitions_known", False, bool),
                  rewards_known=_file_value(data, "rewards_known", False, bool),
                  suggested_transition_alpha=_file_value(data, "transition_prior_alpha", 0.5, float),
                  name=_file_value(data, "name", path.stem, str))
    try:
        return ARLProblem(num_actions=num_actions, transitions=trans, reward_means=means, reward_scale=scale,
                          **fields)
    except ConfigError as err:
        raise ConfigError(f"file: {path.name}: {err}") from None
