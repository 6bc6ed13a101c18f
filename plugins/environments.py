"""Built-in environments: the paper's bandit, forks, Double-Loop, random MDPs and files.

Counts of episodes and steps are bounded by ``arlkit.limits.MAX_STEPS`` and priors by
``MAX_PSEUDO_COUNT``; the sizes that depend on several keys (the ``[S, A, S]`` table, the
total number of steps) are checked by the constructors in :mod:`arlkit.environments`
before they allocate."""

from __future__ import annotations

import inspect

import attrs
import numpy as np

from arlkit import environments as envs
from arlkit.errors import ConfigError
from arlkit.hookspecs import hookimpl
from arlkit.limits import MAX_MAGNITUDE, MAX_PSEUDO_COUNT, MAX_STEPS
from arlkit.params import REQUIRED, param
from arlkit.problem_file import load_problem
from arlkit.registry import component

__all__ = ["BanditConfig", "CategoricalBanditConfig", "SafeRiskyConfig", "LateForkConfig",
    "EarlyForkConfig", "DoubleLoopConfig", "RandomMDPConfig", "FileConfig", "register_environments"]

def _default(builder, key: str):
    """The default of ``builder``'s argument ``key``: each default is written once, in the
    builder of :mod:`arlkit.environments` (the Python API), and its config reads it here."""
    return inspect.signature(builder).parameters[key].default


_TRANSITIONS = param("known", "whether the agent is told the transitions (known) or must learn them (unknown)",
                     choices=("known", "unknown"))


@component("environment", "bandit")
@attrs.frozen
class BanditConfig:
    """Bernoulli bandit: one state, one step per episode (trial)."""

    p: tuple = param(_default(envs.bandit, "p"),
        "arm means, one per arm", kind="floats", ge=0.0, le=1.0)
    trials: int = param(_default(envs.bandit, "trials"),
        "number of trials (episodes)", ge=1, le=MAX_STEPS)

    def build(self):
        return attrs.evolve(envs.bandit(self.p, self.trials), name=f"bandit:p={';'.join(map(str, self.p))}")


@component("environment", "categorical-bandit")
@attrs.frozen
class CategoricalBanditConfig:
    """Bandit with categorical rewards: every arm pays one of the levels, with its own probabilities.

    Fields: levels [0;0.5;1] (K distinct numbers); probs [0;1;0;0.5;0;0.5] (K per arm, arm
    after arm: the default is a sure 0.5 against a fair coin for 0 or 1, equal means and
    different variances); trials [30]; reward_prior [auto: 0.5 on every level] (1, K, or K
    per arm: the agent's default Dirichlet prior).
    """

    levels: tuple = param(_default(envs.categorical_bandit, "levels"),
        "the K reward levels every arm can pay (distinct numbers)", kind="floats", ge=-MAX_MAGNITUDE,
        le=MAX_MAGNITUDE)
    probs: tuple = param((0.0, 1.0, 0.0, 0.5, 0.0, 0.5), "each arm's K level probabilities, arm after arm (the "
                                                          "number of arms is len(probs) / K)", kind="floats",
                         ge=0.0, le=1.0)
    trials: int = param(_default(envs.categorical_bandit, "trials"),
        "number of trials (episodes)", ge=1, le=MAX_STEPS)
    reward_prior: tuple | None = param(None, "the agent's default Dirichlet prior: 1 number, K (per level) or K "
                                             "per arm (auto: 0.5)", kind="floats", gt=0.0, le=MAX_PSEUDO_COUNT,
                                       optional=True)

    @levels.validator
    def _distinct(self, attribute, value):  # two equal levels would be one level split in two
        if len(set(value)) != len(value):
            raise ConfigError(f"categorical-bandit: levels must be distinct numbers, got "
                              f"{';'.join(map(str, value))}")

    def build(self):
        K = len(self.levels)
        if len(self.probs) % K:
            raise ConfigError(f"categorical-bandit: probs lists {len(self.probs)} numbers; give K = {K} per arm "
                              f"(one per level), arm after arm")
        arms = len(self.probs) // K
        probs = np.reshape(self.probs, (arms, K))
        prior = None
        if self.reward_prior is not None:
            if len(self.reward_prior) not in (1, K, arms * K):
                raise ConfigError(f"categorical-bandit: reward_prior lists {len(self.reward_prior)} numbers; give 1, "
                                  f"K = {K} (one per level) or K per arm = {arms * K}")
            prior = np.broadcast_to(np.reshape(self.reward_prior, (-1, K) if len(self.reward_prior) > 1 else (1, 1)),
                                    (arms, K))
        problem = envs.categorical_bandit(self.levels, probs, self.trials, prior=prior)
        return attrs.evolve(problem, name="categorical-bandit:levels=" + ";".join(map(str, self.levels))
                            + ",probs=" + ";".join(map(str, self.probs)))


@component("environment", "safe-risky")
@attrs.frozen
class SafeRiskyConfig:
    """A ring of states, each with a safe action (a sure reward) and a risky one (0 or 1).

    Both actions move on to the next state. Categorical rewards over the levels (0, safe, 1)
    for every pair: rewards of close means and very different variances. Fields: risky
    [0.3;0.6;0.7] (the risky action's chance of 1, one per state: the number of states);
    safe [0.5]; length [6] (steps per episode from state 0); episodes [20]; transitions
    [known]; transition_alpha [0.5].
    """

    risky: tuple = param(_default(envs.safe_risky, "risky"),
        "each state's risky action: its chance of paying 1 (else 0); one per state", kind="floats", ge=0.0, le=1.0)
    safe: float = param(_default(envs.safe_risky, "safe"),
        "what every safe action pays, surely (a level strictly between 0 and 1)", gt=0.0, lt=1.0)
    length: int = param(_default(envs.safe_risky, "length"),
        "steps per episode (from state 0 around the ring)", ge=1, le=MAX_STEPS)
    episodes: int = param(_default(envs.safe_risky, "episodes"),
        "number of episodes", ge=1, le=MAX_STEPS)
    transitions: str = _TRANSITIONS
    transition_alpha: float = param(_default(envs.safe_risky, "transition_alpha"),
        "Dirichlet prior the agent uses when transitions are unknown", gt=0.0, le=MAX_PSEUDO_COUNT)

    def build(self):
        problem = envs.safe_risky(self.risky, self.safe, self.length, self.episodes,
                                  transitions_known=self.transitions == "known", transition_alpha=self.transition_alpha)
        return attrs.evolve(problem, name="safe-risky:risky=" + ";".join(map(str, self.risky)) + f",safe={self.safe}")


@component("environment", "late-fork")
@attrs.frozen
class LateForkConfig:
    """Late Fork(N): N unavoidable steps, then a fork whose actions pay 0.0 or 1.0."""

    n: int = param(_default(envs.late_fork, "n"),
        "number of unavoidable states before the fork", ge=1)
    episodes: int = param(_default(envs.late_fork, "episodes"),
        "number of episodes (N+1 steps each)", ge=1, le=MAX_STEPS)
    transitions: str = _TRANSITIONS
    transition_alpha: float = param(_default(envs.late_fork, "transition_alpha"),
        "Dirichlet prior the agent uses when transitions are unknown", gt=0.0, le=MAX_PSEUDO_COUNT)

    def build(self):
        return envs.late_fork(self.n, self.episodes, transitions_known=self.transitions == "known",
                              transition_alpha=self.transition_alpha)


@component("environment", "early-fork")
@attrs.frozen
class EarlyForkConfig:
    """Early Fork(N): a fork at the start into two chains; only chain A's last step pays (1).

    rewards=paper (the default) reads the paper: Bernoulli rewards on the levels {0, 1}, chain
    A's last step pays 1, chain B's last step pays 1 with chance chain_b (0), every other step
    0, so an episode pays at most 1; pays=first or pays=fork moves each chain's paying step to
    its first state or to the fork action (the same prior: a check of where a planner queries). rewards=scaled is arlkit's first build (fork 1.0 / 1.0,
    chain A 1.0, chain B 0.5 at every step, every reward scaled by 1/N), which the records
    made before the rebuild used."""

    n: int = param(_default(envs.early_fork, "n"),
        "steps per episode (the fork plus a chain of N-1 states)", ge=2)
    episodes: int = param(_default(envs.early_fork, "episodes"),
        "number of episodes (N steps each)", ge=1, le=MAX_STEPS)
    transitions: str = _TRANSITIONS
    transition_alpha: float = param(_default(envs.early_fork, "transition_alpha"),
        "Dirichlet prior the agent uses when transitions are unknown", gt=0.0, le=MAX_PSEUDO_COUNT)
    rewards: str = param(_default(envs.early_fork, "rewards"),
        "which reward build: paper (levels {0, 1}, only the chains' last steps pay) or scaled (arlkit's first"
        " build: every step pays, scaled by 1/N)",
        choices=envs.EARLY_FORK_REWARDS)
    chain_b: float = param(_default(envs.early_fork, "chain_b"),
        "rewards=paper: chain B's paying step's chance of paying 1", ge=0.0, le=1.0)
    pays: str = param(_default(envs.early_fork, "pays"),
        "rewards=paper: which step of each chain pays: last (its last state), first (its first state) or fork (the"
        " fork action entering it)", choices=envs.EARLY_FORK_PAYS)

    def build(self):
        return envs.early_fork(self.n, self.episodes, transitions_known=self.transitions == "known",
                               transition_alpha=self.transition_alpha, rewards=self.rewards, chain_b=self.chain_b,
                               pays=self.pays)


@component("environment", "double-loop")
@attrs.frozen
class DoubleLoopConfig:
    """Double-Loop(L) (Dearden 1998): regular RL with known rewards and unknown transitions."""

    l: int = param(_default(envs.double_loop, "length"),
        "loop length L (2L+1 states)", ge=1)
    steps: int = param(_default(envs.double_loop, "steps"),
        "number of steps (one continuing episode)", ge=1, le=MAX_STEPS)
    discount: float = param(_default(envs.double_loop, "discount"),
        "planning discount", gt=0.0, le=1.0)

    def build(self):
        return envs.double_loop(self.l, self.steps, self.discount)


@component("environment", "random-mdp")
@attrs.frozen
class RandomMDPConfig:
    """A random MDP from the generating prior (Beta(0.5,0.5) rewards, Dirichlet(0.2) rows)."""

    seed: int = param(_default(envs.random_mdp, "seed"),
        "which MDP to draw (the same seed always gives the same MDP)", ge=0)
    states: int = param(_default(envs.random_mdp, "states"),
        "number of states", ge=1)
    actions: int = param(_default(envs.random_mdp, "actions"),
        "actions per state", ge=1)
    steps: int = param(_default(envs.random_mdp, "steps"),
        "steps in the single episode", ge=1, le=MAX_STEPS)
    reward_alpha: float = param(_default(envs.random_mdp, "reward_alpha"),
        "Beta(a, a) prior that generates the reward means", gt=0.0, le=MAX_PSEUDO_COUNT)
    transition_alpha: float = param(_default(envs.random_mdp, "transition_alpha"),
        "Dirichlet(a) prior that generates the rows", gt=0.0, le=MAX_PSEUDO_COUNT)
    transitions: str = param("unknown", "whether the agent is told the transitions", choices=("known", "unknown"))
    levels: tuple | None = param(None, "categorical rewards: the K reward levels, each pair's probabilities ~ "
                                       "Dirichlet(reward_alpha) (auto: Bernoulli rewards)", kind="floats",
                                 ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE, optional=True)

    def build(self):
        return envs.random_mdp(self.seed, self.states, self.actions, self.steps, self.reward_alpha,
                               self.transition_alpha, transitions_known=self.transitions == "known",
                               levels=self.levels)


@component("environment", "file")
@attrs.frozen
class FileConfig:
    """A tabular ARL problem loaded from a TOML or JSON file (format in docs/foundation.md)."""

    path: str = param(REQUIRED, "path to a .toml or .json problem file", kind=str)

    def build(self):
        return load_problem(self.path)


@hookimpl
def register_environments(register):
    for cls in (BanditConfig, CategoricalBanditConfig, SafeRiskyConfig, LateForkConfig, EarlyForkConfig, DoubleLoopConfig, RandomMDPConfig, FileConfig):
        register(cls)
