"""Model-free ARL agents (paper Section 3.4): an epsilon-greedy Q-learner and query heuristics.

Agents:

* ``q-learner``: the learner with a swappable query heuristic, ``query=first-n`` (default),
  ``mcch``, ``always`` or ``never``; the heuristic's keys are given flat, e.g.
  ``q-learner:query=mcch,mu=100,epsilon=0.2``.
* ``first-n``: the learner with the First-N heuristic (``first-n:n=3,epsilon=0.1``).
* ``mcch``: the learner with the Mind-Changing Cost Heuristic (``mcch:mu=2``).

Query heuristics (kind ``query-heuristic``): ``always``, ``never``, ``first-n``, ``mcch``.
Every parameter and its default is listed by ``arlkit plugins`` and in ``docs/modelfree.md``.
"""

from __future__ import annotations

import attrs

from arlkit.compose import PartSlot, parse_with_parts, resolved_parts
from arlkit.errors import SpecError
from arlkit.hookspecs import hookimpl
from arlkit.modelfree.heuristics import MCCH, AlwaysQuery, FirstN, NeverQuery
from arlkit.modelfree.learner import QLearner, QLearnerAgent, optimistic_init_value
from arlkit.params import param
from arlkit.registry import component


# --- query heuristics ---------------------------------------------------------------------
@component("query-heuristic", "always")
@attrs.frozen
class AlwaysConfig:
    """Query every step (plain RL that pays c on every step)."""

    def build(self, task, learner):
        return AlwaysQuery()


@component("query-heuristic", "never")
@attrs.frozen
class NeverConfig:
    """Never query: a TD learner that can learn nothing about rewards (paper Section 3.2)."""

    def build(self, task, learner):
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

    def build(self, task, learner):
        return FirstN(task, self.n)


@component("query-heuristic", "mcch")
@attrs.frozen
class MCCHConfig:
    """MCCH: query while c*mu < E*(Q_max - V_t); once stopped, never query again.

    E = episodes left, (horizon - t) / steps_per_episode; Q_max = task.max_episode_return()
    (largest reward scale times steps per episode); V_t = max_a Q(start, a) clipped to
    [0, Q_max]. After the stop the learner neither explores nor updates: it exploits its
    fixed Q-values greedily. Since E * Q_max = (horizon - t) * R_max, while V_t is near 0
    MCCH queries roughly every step t < horizon - c*mu/R_max: choose mu for the number of
    steps to query (the paper tuned mu per task).

    Parameters: mu [190] (> 0; 190 was tuned on Rand-25, 280 suits Late Fork(4) x 30).
    """

    mu: float = param(190.0, "the paper's mu > 0, standing in for the number of queries needed to change "
                             "its mind; larger mu stops querying sooner (tune it per task)", gt=0.0)

    def build(self, task, learner):
        return MCCH(task, learner, self.mu)


# --- the learner agents --------------------------------------------------------------------
_QUERY_SLOT_HELP = "the query heuristic: first-n, mcch, always or never (its keys are given flat)"


@component("agent", "q-learner")
@attrs.frozen
class QLearnerConfig:
    """Epsilon-greedy tabular Q-learner that learns only from observed rewards.

    The query heuristic is a swappable part: query=first-n (default), mcch, always or never,
    with the heuristic's own keys given flat (q-learner:query=mcch,mu=280).

    Parameters (defaults in brackets):
        epsilon [0.1]: probability of an exploratory step (uniform over the actions the
            heuristic allows; First-N excludes pairs already queried n times).
        learning_rate [0.5]: the Q-learning step size (with lr_schedule=visits, the floor).
        lr_schedule [constant]: ``constant`` or ``visits`` (step size max(1/k, learning_rate)
            on a pair's k-th update: a running mean early on).
        discount [0.95]: the Q-learning discount.
        init [zero]: initial Q-values, ``zero`` or ``optimistic`` (optimistic_value).
        optimistic_value [auto]: the optimistic initial value; auto = R_max * min(L, 1/(1-discount)).
        unqueried [skip]: what a step without a query teaches: ``skip`` = nothing; ``mean`` =
            a Q-learning update with the pair's mean observed reward (if it was ever queried).
        query [first-n]: the query heuristic part, with its own keys (n for first-n, mu for mcch).
    """

    epsilon: float = param(0.1, "probability of an exploratory (uniformly random allowed) action", ge=0.0, le=1.0)
    learning_rate: float = param(0.5, "Q-learning step size (the floor when lr_schedule=visits)", gt=0.0, le=1.0)
    lr_schedule: str = param("constant", "constant step size, or visits: max(1/k, learning_rate) on a pair's "
                                         "k-th update", choices=("constant", "visits"))
    discount: float = param(0.95, "Q-learning discount", gt=0.0, le=1.0)
    init: str = param("zero", "initial Q-values: zero, or optimistic (optimistic_value)",
                      choices=("zero", "optimistic"))
    optimistic_value: float | None = param(None, "initial Q-value for init=optimistic (auto: R_max * "
                                                 "min(steps per episode, 1/(1-discount)))", kind=float, ge=0.0,
                                           optional=True)
    unqueried: str = param("skip", "what a step without a query teaches: skip (nothing) or mean (a TD update "
                                   "with the mean observed reward of the pair)", choices=("skip", "mean"))
    parts: dict | None = attrs.field(default=None, repr=False, eq=False)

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
        return resolved_parts(self)["query"].config(registry)

    def build(self, task, seed, oracle=None):
        init = 0.0
        if self.init == "optimistic":
            init = (optimistic_init_value(task, self.discount) if self.optimistic_value is None
                    else self.optimistic_value)
        learner = QLearner(task, learning_rate=self.learning_rate, lr_schedule=self.lr_schedule,
                           discount=self.discount, init_value=init, unqueried=self.unqueried)
        heuristic = self.heuristic_config().build(task, learner)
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
    """Q-learner + MCCH: query while c*mu < E*(Q_max - V_t), then exploit (mu=190).

    Accepts every q-learner key (epsilon, learning_rate, ...) plus mu [190]; the heuristic
    is fixed (use q-learner:query=... for another).
    """

    part_slots = (PartSlot("query", "query-heuristic", "mcch", "fixed: mcch (mu=190 is its key)"),)
    fixed_query = "mcch"


@hookimpl
def register_query_heuristics(register):
    for cls in (AlwaysConfig, NeverConfig, FirstNConfig, MCCHConfig):
        register(cls)


@hookimpl
def register_agents(register):
    for cls in (QLearnerConfig, FirstNAgentConfig, MCCHAgentConfig):
        register(cls)
