"""Built-in belief models: Beta-Bernoulli and known rewards; Dirichlet and known transitions."""

from __future__ import annotations

import attrs

from arlkit.belief import RewardBelief, TransitionBelief
from arlkit.hookspecs import hookimpl
from arlkit.limits import MAX_PSEUDO_COUNT
from arlkit.params import param
from arlkit.registry import component


@component("belief", "beta-bernoulli")
@attrs.frozen
class BetaBernoulliConfig:
    """Beta(reward_alpha, reward_beta) prior on every Bernoulli reward mean."""

    target = "rewards"
    reward_alpha: float = param(0.5, "Beta prior pseudo-count of successes", gt=0.0, le=MAX_PSEUDO_COUNT)
    reward_beta: float = param(0.5, "Beta prior pseudo-count of failures", gt=0.0, le=MAX_PSEUDO_COUNT)

    def build(self, task):
        return RewardBelief.beta_bernoulli(task, self.reward_alpha, self.reward_beta)


@component("belief", "known-rewards")
@attrs.frozen
class KnownRewardsConfig:
    """The reward means are known (regular RL tasks such as Double-Loop)."""

    target = "rewards"

    def build(self, task):
        return RewardBelief.known_rewards(task)


@component("belief", "dirichlet")
@attrs.frozen
class DirichletConfig:
    """Symmetric Dirichlet prior on every transition row (auto: the environment's suggested alpha)."""

    target = "transitions"
    transition_alpha: float | None = param(None, "Dirichlet pseudo-count per next state", kind=float, gt=0.0,
                                           le=MAX_PSEUDO_COUNT, optional=True)

    def build(self, task):
        alpha = task.suggested_transition_alpha if self.transition_alpha is None else self.transition_alpha
        return TransitionBelief.dirichlet(task, alpha)


@component("belief", "known-transitions")
@attrs.frozen
class KnownTransitionsConfig:
    """The transitions are known (the environment reveals them)."""

    target = "transitions"

    def build(self, task):
        return TransitionBelief.known_transitions(task)


@hookimpl
def register_beliefs(register):
    for cls in (BetaBernoulliConfig, KnownRewardsConfig, DirichletConfig, KnownTransitionsConfig):
        register(cls)
