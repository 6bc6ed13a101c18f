"""Built-in environments: the paper's bandit, forks, Double-Loop, random MDPs and files.

Counts of episodes and steps are bounded by ``arlkit.limits.MAX_STEPS`` and priors by
``MAX_PSEUDO_COUNT``; the sizes that depend on several keys (the ``[S, A, S]`` table, the
total number of steps) are checked by the constructors in :mod:`arlkit.environments`
before they allocate."""

from __future__ import annotations

import attrs

from arlkit import environments as envs
from arlkit.hookspecs import hookimpl
from arlkit.limits import MAX_PSEUDO_COUNT, MAX_STEPS
from arlkit.params import REQUIRED, param
from arlkit.registry import component

_TRANSITIONS = param("known", "whether the agent is told the transitions (known) or must learn them (unknown)",
                     choices=("known", "unknown"))


@component("environment", "bandit")
@attrs.frozen
class BanditConfig:
    """Bernoulli bandit: one state, one step per episode (trial)."""

    p: tuple = param((0.2, 0.8), "arm means, one per arm", kind="floats", ge=0.0, le=1.0)
    trials: int = param(30, "number of trials (episodes)", ge=1, le=MAX_STEPS)

    def build(self):
        return attrs.evolve(envs.bandit(self.p, self.trials), name=f"bandit:p={';'.join(map(str, self.p))}")


@component("environment", "late-fork")
@attrs.frozen
class LateForkConfig:
    """Late Fork(N): N unavoidable steps, then a fork whose actions pay 0.0 or 1.0."""

    n: int = param(2, "number of unavoidable states before the fork", ge=1)
    episodes: int = param(30, "number of episodes (N+1 steps each)", ge=1, le=MAX_STEPS)
    transitions: str = _TRANSITIONS
    transition_alpha: float = param(0.5, "Dirichlet prior the agent uses when transitions are unknown", gt=0.0,
                                    le=MAX_PSEUDO_COUNT)

    def build(self):
        return envs.late_fork(self.n, self.episodes, transitions_known=self.transitions == "known",
                              transition_alpha=self.transition_alpha)


@component("environment", "early-fork")
@attrs.frozen
class EarlyForkConfig:
    """Early Fork(N): a fork at the start into chains paying 1.0 or 0.5 (scaled by 1/N) per step."""

    n: int = param(5, "steps per episode (the fork plus a chain of N-1 states)", ge=2)
    episodes: int = param(30, "number of episodes (N steps each)", ge=1, le=MAX_STEPS)
    transitions: str = _TRANSITIONS
    transition_alpha: float = param(0.5, "Dirichlet prior the agent uses when transitions are unknown", gt=0.0,
                                    le=MAX_PSEUDO_COUNT)

    def build(self):
        return envs.early_fork(self.n, self.episodes, transitions_known=self.transitions == "known",
                               transition_alpha=self.transition_alpha)


@component("environment", "double-loop")
@attrs.frozen
class DoubleLoopConfig:
    """Double-Loop(L) (Dearden 1998): regular RL with known rewards and unknown transitions."""

    l: int = param(4, "loop length L (2L+1 states)", ge=1)
    steps: int = param(1000, "number of steps (one continuing episode)", ge=1, le=MAX_STEPS)
    discount: float = param(0.95, "planning discount", gt=0.0, le=1.0)

    def build(self):
        return envs.double_loop(self.l, self.steps, self.discount)


@component("environment", "random-mdp")
@attrs.frozen
class RandomMDPConfig:
    """A random MDP from the generating prior (Beta(0.5,0.5) rewards, Dirichlet(0.2) rows)."""

    seed: int = param(0, "which MDP to draw (the same seed always gives the same MDP)", ge=0)
    states: int = param(5, "number of states", ge=1)
    actions: int = param(3, "actions per state", ge=1)
    steps: int = param(100, "steps in the single episode", ge=1, le=MAX_STEPS)
    reward_alpha: float = param(0.5, "Beta(a, a) prior that generates the reward means", gt=0.0,
                                le=MAX_PSEUDO_COUNT)
    transition_alpha: float = param(0.2, "Dirichlet(a) prior that generates the rows", gt=0.0, le=MAX_PSEUDO_COUNT)
    transitions: str = param("unknown", "whether the agent is told the transitions", choices=("known", "unknown"))

    def build(self):
        return envs.random_mdp(self.seed, self.states, self.actions, self.steps, self.reward_alpha,
                               self.transition_alpha, transitions_known=self.transitions == "known")


@component("environment", "file")
@attrs.frozen
class FileConfig:
    """A tabular ARL problem loaded from a TOML or JSON file (format in the README)."""

    path: str = param(REQUIRED, "path to a .toml or .json problem file", kind=str)

    def build(self):
        return envs.load_problem(self.path)


@hookimpl
def register_environments(register):
    for cls in (BanditConfig, LateForkConfig, EarlyForkConfig, DoubleLoopConfig, RandomMDPConfig, FileConfig):
        register(cls)
