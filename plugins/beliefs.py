"""Built-in belief models: Beta-Bernoulli, categorical (Dirichlet over reward levels) and known
rewards; Dirichlet and known transitions.

Every prior key takes one number (every pair) or a list per state-action pair (row-major
over the padded ``[S, A]`` table; :func:`arlkit.priors.pair_table` lists the lengths each
key accepts). ``auto`` is the environment's own prior: a problem file's per-pair table, or
the prior the paper used for the environment.
"""

from __future__ import annotations

import attrs

import numpy as np

from arlkit.belief import CategoricalRewardBelief, RewardBelief, TransitionBelief
from arlkit.errors import ConfigError
from arlkit.hookspecs import hookimpl
from arlkit.limits import MAX_PSEUDO_COUNT
from arlkit.params import param
from arlkit.priors import pair_table
from arlkit.registry import component

__all__ = ["BetaBernoulliConfig", "CategoricalConfig", "KnownRewardsConfig", "DirichletConfig",
    "KnownTransitionsConfig", "register_beliefs"]

_PRIOR_LIST = "(one number, or one per state-action pair: S*A numbers, row-major over [S, A])"


@component("belief", "beta-bernoulli")
@attrs.frozen
class BetaBernoulliConfig:
    """Beta(reward_alpha, reward_beta) prior on each Bernoulli reward mean, per pair or shared.

    Fields: reward_alpha, reward_beta: the pseudo-counts of successes and failures, one
    number or S*A (auto: the environment's per-pair prior if it has one, else 0.5).
    """

    target = "rewards"
    reward_alpha: tuple | None = param(None, f"Beta prior pseudo-count of successes {_PRIOR_LIST} (auto: the "
                                             "environment's prior, else 0.5)", kind="floats", gt=0.0,
                                       le=MAX_PSEUDO_COUNT, optional=True)
    reward_beta: tuple | None = param(None, f"Beta prior pseudo-count of failures {_PRIOR_LIST} (auto: the "
                                            "environment's prior, else 0.5)", kind="floats", gt=0.0,
                                      le=MAX_PSEUDO_COUNT, optional=True)

    def build(self, task):
        _check_two_levels(task)
        prior = getattr(task, "reward_prior", None)  # [S, A, 2]: (failures, successes)
        alpha = beta = 0.5
        if prior is not None:
            beta, alpha = prior[..., 0], prior[..., 1]
        if self.reward_alpha is not None:
            alpha = pair_table(self.component_name, "reward_alpha", self.reward_alpha, task)
        if self.reward_beta is not None:
            beta = pair_table(self.component_name, "reward_beta", self.reward_beta, task)
        return RewardBelief.beta_bernoulli(task, alpha, beta)


def _check_two_levels(task) -> None:
    """Beta-Bernoulli needs rewards of two levels ``(0, scale)`` with ``scale >= 0``."""
    if not getattr(task, "categorical_rewards", False):
        return
    levels = task.reward_levels
    avail = np.arange(task.max_actions)[None, :] < task.num_actions[:, None]
    if levels.shape[2] != 2 or (levels[avail][:, 0] != 0).any() or (levels[avail][:, 1] < 0).any():
        raise ConfigError(f"beta-bernoulli: {task.name or 'the environment'} has categorical rewards with "
                          f"{levels.shape[2]} levels per pair, not the two levels (0, scale); use rewards=categorical")


@component("belief", "categorical")
@attrs.frozen
class CategoricalConfig:
    """Dirichlet prior over each pair's reward levels (categorical rewards; Bernoulli is two levels).

    The levels are the environment's (Bernoulli rewards: ``0`` and the scale). Fields:
    reward_prior: the concentration of each level: one number (every level of every pair),
    K (one per level, the same for every pair) or S*A*K (every entry, row-major); auto: the
    environment's per-pair prior if it has one, else 0.5.
    """

    target = "rewards"
    reward_prior: tuple | None = param(None, "Dirichlet concentration per reward level: one number, K (one per "
                                             "level) or S*A*K (every pair and level), row-major (auto: the "
                                             "environment's prior, else 0.5)", kind="floats", gt=0.0,
                                       le=MAX_PSEUDO_COUNT, optional=True)

    def build(self, task):
        K = int(task.reward_levels.shape[2])
        if self.reward_prior is not None:
            prior = pair_table(self.component_name, "reward_prior", self.reward_prior, task, inner=K,
                               inner_symbol="K", inner_name="reward level", inner_alone=True, per_pair_rows=False)
        elif getattr(task, "reward_prior", None) is not None:
            prior = task.reward_prior
        else:
            prior = 0.5
        return CategoricalRewardBelief.dirichlet(task, prior)


@component("belief", "known-rewards")
@attrs.frozen
class KnownRewardsConfig:
    """The reward means are known (regular RL tasks such as Double-Loop)."""

    target = "rewards"

    def build(self, task):
        if getattr(task, "categorical_rewards", False):
            return CategoricalRewardBelief.known_rewards(task)
        return RewardBelief.known_rewards(task)


@component("belief", "dirichlet")
@attrs.frozen
class DirichletConfig:
    """Dirichlet prior on each transition row (auto: the environment's prior).

    Fields: transition_alpha: the pseudo-count of each next state: one number (every row,
    symmetric), S*A (one per pair, symmetric in its row) or S*A*S (every entry); auto: the
    environment's per-pair prior if it has one, else its suggested symmetric alpha.
    """

    target = "transitions"
    transition_alpha: tuple | None = param(None, "Dirichlet pseudo-count per next state: one number, S*A (one "
                                                 "per state-action pair) or S*A*S (every entry), row-major (auto: "
                                                 "the environment's prior)", kind="floats", gt=0.0,
                                           le=MAX_PSEUDO_COUNT, optional=True)

    def build(self, task):
        if self.transition_alpha is not None:
            alpha = pair_table(self.component_name, "transition_alpha", self.transition_alpha, task,
                               inner=task.num_states, inner_symbol="S", per_pair_rows=True)
        elif getattr(task, "transition_prior", None) is not None:
            alpha = task.transition_prior
        else:
            alpha = task.suggested_transition_alpha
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
    for cls in (BetaBernoulliConfig, CategoricalConfig, KnownRewardsConfig, DirichletConfig, KnownTransitionsConfig):
        register(cls)
