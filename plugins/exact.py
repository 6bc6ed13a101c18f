"""The exact Bayes-optimal ARL policy as an agent: ``bayes-optimal``.

``arlkit run --env bandit --agent bayes-optimal --episodes 30``; keys ``max_states``,
``reduce`` and the belief parts' (``reward_alpha``, ``reward_beta``). See docs/exact.md.
"""

from __future__ import annotations

import attrs

from arlkit.agents.base import BeliefAgentConfig, build_belief
from arlkit.compose import Parts, parts_field
from arlkit.exact.agent import BayesOptimalAgent
from arlkit.exact.solver import BayesSolution, solve_cached
from arlkit.hookspecs import hookimpl
from arlkit.params import param
from arlkit.registry import component

__all__ = ["BayesOptimalConfig", "register_agents", "register_commands"]


@component("agent", "bayes-optimal")
@attrs.frozen
class BayesOptimalConfig(BeliefAgentConfig):
    """The exact Bayes-optimal ARL policy, by backward induction over belief states.

    For k-armed bandits and tabular MDPs with known transitions and Beta-Bernoulli,
    categorical (Dirichlet over reward levels) or known rewards, in ARL or regular RL. The problem is solved once per process and
    prior (then cached); a problem whose belief-state bound exceeds ``max_states`` is refused.

    Fields (spec keys), with defaults:
        max_states: the budget of belief states (5,000,000; 16 bytes each).
        reduce: the exact reductions, exchangeable pairs and decision-irrelevant pairs
            (true; false keeps every count, for checking).
    Parts: the belief ``rewards`` (auto: beta-bernoulli with reward_alpha, reward_beta,
    categorical with reward_prior for categorical rewards, or known-rewards) and
    ``transitions`` (auto; they must be known).
    """

    max_states: int = param(5_000_000, "budget of belief states; a larger problem is refused", ge=1,
                            le=1_000_000_000)
    reduce: bool = param(True, "exact state reductions: exchangeable pairs, decision-irrelevant pairs")
    parts: Parts = parts_field()

    def build(self, task, seed, oracle=None):
        from arlkit.registry import get_registry

        belief = build_belief(get_registry(), self, task)
        solution = solve_cached(task, belief.rewards, belief.transitions, reduce=self.reduce,
                                max_states=self.max_states)
        return BayesOptimalAgent(task, solution, belief)

    def solution(self, task) -> BayesSolution:
        """The (cached) exact solution of ``task`` under this config's prior."""
        from arlkit.registry import get_registry

        belief = build_belief(get_registry(), self, task)
        return solve_cached(task, belief.rewards, belief.transitions, reduce=self.reduce, max_states=self.max_states)


@hookimpl
def register_agents(register):
    register(BayesOptimalConfig)


@hookimpl
def register_commands(register):
    from arlkit.cli import evaluate

    register("evaluate", evaluate.add_evaluate, evaluate.cmd_evaluate,
             "agents' returns against the exact Bayes-optimal policy on problems drawn from the prior, paired by draw")
