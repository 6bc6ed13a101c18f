"""Pathology demonstrations (paper Section 3.2): RL principles that never query in ARL.

* ``psrl``: posterior (Thompson) sampling; a sampled model is treated as known.
* ``optimistic``: optimism in the face of uncertainty (upper-confidence reward means).

Both keep a belief (the ``rewards``/``transitions`` parts, as every belief agent does) and
never query, so their reward belief never moves from the prior: run them with
``arlkit run --env bandit --agent psrl`` to see why ARL needs its own methods.
"""

from __future__ import annotations

import attrs

from arlkit.agents.base import BeliefAgentConfig, build_belief
from arlkit.compose import Parts, parts_field
from arlkit.hookspecs import hookimpl
from arlkit.modelfree.pathologies import OptimisticAgent, PSRLAgent
from arlkit.params import param
from arlkit.registry import component

__all__ = ["PSRLConfig", "OptimisticConfig", "register_agents"]

_REPLAN = param(None, "replan every this many steps as well as at each episode start (auto: only at "
                      "episode starts)", kind=int, ge=1, optional=True)


def _registry():
    from arlkit.registry import get_registry

    return get_registry()


@component("agent", "psrl")
@attrs.frozen
class PSRLConfig(BeliefAgentConfig):
    """Posterior sampling (PSRL/Thompson): a Section 3.2 pathology that never queries.

    Each episode it acts optimally in a model sampled from its belief; it treats that model as
    known, so it never pays to see a reward and its reward belief never moves.

    Parameters: replan_every [auto: once per episode]; the belief parts rewards [auto] and
    transitions [auto] with their keys (reward_alpha, reward_beta, transition_alpha).
    """

    replan_every: int | None = _REPLAN
    parts: Parts = parts_field()

    def build(self, task, seed, oracle=None):
        return PSRLAgent(task, seed, build_belief(_registry(), self, task), self.replan_every)


@component("agent", "optimistic")
@attrs.frozen
class OptimisticConfig(BeliefAgentConfig):
    """Optimism in the face of uncertainty: a Section 3.2 pathology that never queries.

    It acts optimally with reward means raised to min(1, mean + bonus/sqrt(alpha+beta)) and
    posterior-mean transitions; it treats that MDP as known, so it never queries.

    Parameters: bonus [1.0]; replan_every [auto: once per episode]; the belief parts rewards
    [auto] and transitions [auto] with their keys.
    """

    bonus: float = param(1.0, "optimism bonus: reward means are raised by bonus/sqrt(alpha+beta)", ge=0.0)
    replan_every: int | None = _REPLAN
    parts: Parts = parts_field()

    def build(self, task, seed, oracle=None):
        return OptimisticAgent(task, seed, build_belief(_registry(), self, task), self.bonus, self.replan_every)


@hookimpl
def register_agents(register):
    for cls in (PSRLConfig, OptimisticConfig):
        register(cls)
