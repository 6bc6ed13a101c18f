"""The exact Bayes-optimal ARL policy as an agent: ``bayes-optimal``.

``arlkit run --env bandit --agent bayes-optimal --episodes 30``; keys ``max_states``,
``reduce`` and the belief parts' (``reward_alpha``, ``reward_beta``). See docs/exact.md.
"""

from __future__ import annotations

import attrs

from arlkit.exact.agent import BayesOptimalConfig
from arlkit.hookspecs import hookimpl
from arlkit.registry import component

__all__ = ["BayesOptimal", "register_agents", "register_commands"]


@component("agent", "bayes-optimal")
@attrs.frozen
class BayesOptimal(BayesOptimalConfig):
    """The exact Bayes-optimal ARL policy (backward induction over belief states): bandits and
    MDPs with known transitions; refuses problems past max_states."""


@hookimpl
def register_agents(register):
    register(BayesOptimal)


@hookimpl
def register_commands(register):
    from arlkit.cli import evaluate

    register("evaluate", evaluate.add_evaluate, evaluate.cmd_evaluate,
             "agents' returns against the exact Bayes-optimal policy on problems drawn from the prior, paired by draw")
