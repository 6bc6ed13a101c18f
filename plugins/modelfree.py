"""Model-free ARL agents (paper Section 3.4): an epsilon-greedy Q-learner and query heuristics.

Agents:

* ``q-learner``: the learner with a swappable query heuristic, ``query=first-n`` (default),
  ``mcch``, ``always`` or ``never``; the heuristic's keys are given flat, e.g.
  ``q-learner:query=mcch,mu=40,epsilon=0.2``.
* ``first-n``: the learner with the First-N heuristic (``first-n:n=3,epsilon=0.1``).
* ``mcch``: the learner with the Mind-Changing Cost Heuristic (``mcch:mu=40``).

Query heuristics (kind ``query-heuristic``): ``always``, ``never``, ``first-n``, ``mcch``.
Every parameter and its default is listed by ``arlkit plugins`` and in ``docs/modelfree.md``.
"""

from __future__ import annotations

import inspect

import attrs
import numpy as np

from arlkit.compose import Parts, PartSlot, parse_with_parts, parts_field, resolved_parts
from arlkit.errors import SpecError
from arlkit.hookspecs import hookimpl
from arlkit.modelfree.heuristics import MCCH, AlwaysQuery, FirstN, NeverQuery
from arlkit.modelfree.learner import QLearner, QLearnerAgent, optimistic_init_value
from arlkit.params import param
from arlkit.registry import component

__all__ = ["AlwaysConfig", "NeverConfig", "FirstNConfig", "MCCHConfig", "build_heuristic",
    "QLearnerConfig", "FirstNAgentConfig", "MCCHAgentConfig", "register_query_heuristics",
    "register_agents"]

_HEURISTIC_STREAM = 0x4E55  # mixed into the agent seed for the heuristic's generator


# --- query heuristics ---------------------------------------------------------------------
@component("query-heuristic", "always")
@attrs.frozen
class AlwaysConfig:
    """Query every step (plain RL that pays c on every step)."""

    def build(self, task, learner, rng):
        return AlwaysQuery()


@component("query-heuristic", "never")
@attrs.frozen
class NeverConfig:
    """Never query: a TD learner that can learn nothing about rewards (paper Section 3.2)."""

    def build(self, task, learner, rng):
        return NeverQuery()


@component("query-heuristic", "first-n")
@attrs.frozen
class FirstNConfig:
    """First-N: query each state-action pair on its first n visits.

    A pair already queried n times is never picked by an exploratory (epsilon) step; it is
    still taken, without a query, when it is the greedy action.

    Parameters: n [1] (>= 1).
    """

    n: int = param(1, "queries per state-action pair (its first n visits)", ge=1)

    def build(self, task, learner, rng):
        return FirstN(task, self.n)


@component("query-heuristic", "mcch")
@attrs.frozen
class MCCHConfig:
    """MCCH: at each episode start, query the whole episode while c*mu < E*(Q_max - V_t).

    E = whole episodes left (the current one included); Q_max = the best one-episode return
    consistent with the evidence (never-queried pairs at their scale, queried pairs at the
    largest reward they showed: 1 on every Fork once an episode has been queried); V_t = the
    expected one-episode return of the learner's exploiting policy with the observed mean
    rewards. The first episode for which the condition fails is the stop: from then on no
    queries, no exploration, no updates (it exploits its fixed Q-values). A run of one
    episode is cut into periods of `period` steps that play the episodes' part.

    Parameters: mu [40] (> 0); period [auto = ceil(horizon / 20)] (one-episode runs only).
    """

    mu: float = param(40.0, "the paper's mu > 0, standing in for the number of queries needed to change its "
                            "mind: it queries while c*mu < E*(Q_max - V_t)", gt=0.0)
    period: int | None = param(None, "in a run of one episode, the steps between decisions (auto: ceil(horizon "
                                     "/ 20)); not allowed with two or more episodes, where MCCH decides at each "
                                     "episode start", kind=int, ge=1, optional=True)

    def build(self, task, learner, rng):
        return MCCH(task, learner, self.mu, self.period)


def build_heuristic(config, task, learner, rng):
    """``config.build(task, learner, rng)``; a third-party config whose ``build`` takes only
    ``(task, learner)`` (the interface before the generator was passed) still works."""
    from arlkit.registry import build_component

    try:
        params = inspect.signature(config.build).parameters.values()
    except (TypeError, ValueError):
        return build_component(config, task, learner, rng)
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if len(positional) >= 3 or any(p.kind is p.VAR_POSITIONAL for p in params):
        return build_component(config, task, learner, rng)
    return build_component(config, task, learner)


# --- the learner agents --------------------------------------------------------------------
_QUERY_SLOT_HELP = "the query heuristic: first-n, mcch, always or never (its keys are given flat)"


@component("agent", "q-learner")
@attrs.frozen
class QLearnerConfig:
    """Epsilon-greedy tabular Q-learner that learns from every step it takes.

    A queried step teaches it the observed reward; an unqueried step (unqueried=estimate)
    the pair's reward estimate, so values propagate back through unqueried steps. The query
    heuristic is a swappable part: query=first-n (default), mcch, always or never, with the
    heuristic's own keys given flat (q-learner:query=mcch,mu=40).

    Parameters (defaults in brackets; the defaults were chosen by measurement, see
    docs/modelfree.md):
        epsilon [0.1]: probability of an exploratory step (uniform over the actions the
            heuristic allows; First-N excludes pairs already queried n times).
        learning_rate [0.5]: the Q-learning step size (with lr_schedule=visits, the floor).
        lr_schedule [visits]: ``visits`` (step size max(1/k, learning_rate) on a pair's k-th
            update: the first update replaces the initial value) or ``constant``.
        discount [0.95]: the Q-learning discount.
        init [optimistic]: initial Q-values, ``optimistic`` (optimistic_value) or ``zero``.
        optimistic_value [auto]: the optimistic initial value; auto = R_max * min(L, 1/(1-discount)).
        unqueried [estimate]: what a step without a query teaches: ``estimate`` = a Q-learning
            update with the pair's reward estimate; ``skip`` = nothing.
        reward_estimate [empirical]: ``empirical`` = the mean observed reward (a never-queried
            pair has none, and its unqueried steps make no update); ``posterior`` = the
            Beta(reward_prior, reward_prior) posterior mean times the pair's scale.
        reward_prior [0.5]: the Beta prior's pseudo-counts (reward_estimate=posterior).
        replay [backward]: ``backward`` = a step's update waits for its episode's end, then
            the episode's updates run last step first; ``none`` = update after every step
            (always so in a run of one episode).
        query [first-n]: the query heuristic part, with its own keys (n for first-n, mu for mcch).
    """

    epsilon: float = param(0.1, "probability of an exploratory (uniformly random allowed) action", ge=0.0, le=1.0)
    learning_rate: float = param(0.5, "Q-learning step size (the floor when lr_schedule=visits)", gt=0.0, le=1.0)
    lr_schedule: str = param("visits", "visits: step size max(1/k, learning_rate) on a pair's k-th update, or "
                                       "constant", choices=("visits", "constant"))
    discount: float = param(0.95, "Q-learning discount", gt=0.0, le=1.0)
    init: str = param("optimistic", "initial Q-values: optimistic (optimistic_value), or zero",
                      choices=("optimistic", "zero"))
    optimistic_value: float | None = param(None, "initial Q-value for init=optimistic (auto: R_max * "
                                                 "min(steps per episode, 1/(1-discount)))", kind=float, ge=0.0,
                                           optional=True)
    unqueried: str = param("estimate", "what a step without a query teaches: estimate (a TD update with the "
                                       "pair's reward estimate) or skip (nothing)", choices=("estimate", "skip"))
    reward_estimate: str = param("empirical", "a pair's reward estimate: empirical (its mean observed reward) "
                                              "or posterior (the Beta(reward_prior, reward_prior) posterior mean)",
                                 choices=("empirical", "posterior"))
    reward_prior: float = param(0.5, "the Beta prior's pseudo-counts for reward_estimate=posterior", gt=0.0)
    replay: str = param("backward", "backward: a step's update waits for its episode's end, then the episode's "
                                    "updates run last step first (values reach the episode's first step in one "
                                    "episode); none: update after every step (always so in one-episode runs)",
                        choices=("backward", "none"))
    parts: Parts = parts_field()

    part_slots = (PartSlot("query", "query-heuristic", "first-n", _QUERY_SLOT_HELP),)
    fixed_query = None  # set by first-n / mcch: the heuristic may not be changed

    @classmethod
    def from_spec_values(cls, values, registry):
        if cls.fixed_query is not None and "query" in values:
            raise SpecError(f"{cls.component_name}: the query heuristic is fixed to {cls.fixed_query}; "
                            f"use q-learner:query={values['query']} to choose another")
        return parse_with_parts(cls, values, registry, owner=cls.component_name)

    def heuristic_config(self, registry=None):
        if registry is None:
            from arlkit.registry import get_registry

            registry = get_registry()
        return resolved_parts(self, registry)["query"]

    def build(self, task, seed, oracle=None):
        init = 0.0
        if self.init == "optimistic":
            init = (optimistic_init_value(task, self.discount) if self.optimistic_value is None
                    else self.optimistic_value)
        learner = QLearner(task, learning_rate=self.learning_rate, lr_schedule=self.lr_schedule,
                           discount=self.discount, init_value=init, unqueried=self.unqueried,
                           reward_estimate=self.reward_estimate, reward_prior=self.reward_prior,
                           replay=self.replay)
        # The heuristic's own stream, spawned from the agent seed: independent of the
        # learner's epsilon and tie-breaking draws, so a heuristic's draws never shift them.
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), _HEURISTIC_STREAM]))
        heuristic = build_heuristic(self.heuristic_config(), task, learner, rng)
        return QLearnerAgent(task, seed, learner, heuristic, self.epsilon)


@component("agent", "first-n")
@attrs.frozen
class FirstNAgentConfig(QLearnerConfig):
    """Q-learner + First-N: query each state-action pair on its first n visits (n=1).

    Accepts every q-learner key (epsilon, learning_rate, ...) plus n [1]; the heuristic is
    fixed (use q-learner:query=... for another).
    """

    part_slots = (PartSlot("query", "query-heuristic", "first-n", "fixed: first-n (n=1 is its key)"),)
    fixed_query = "first-n"


@component("agent", "mcch")
@attrs.frozen
class MCCHAgentConfig(QLearnerConfig):
    """Q-learner + MCCH: query whole episodes while c*mu < E*(Q_max - V_t), then exploit (mu=40).

    Accepts every q-learner key (epsilon, learning_rate, ...) plus mu [40] and period [auto];
    the heuristic is fixed (use q-learner:query=... for another).
    """

    part_slots = (PartSlot("query", "query-heuristic", "mcch", "fixed: mcch (mu=40 and period are its keys)"),)
    fixed_query = "mcch"


@hookimpl
def register_query_heuristics(register):
    for cls in (AlwaysConfig, NeverConfig, FirstNConfig, MCCHConfig):
        register(cls)


@hookimpl
def register_agents(register):
    for cls in (QLearnerConfig, FirstNAgentConfig, MCCHAgentConfig):
        register(cls)
