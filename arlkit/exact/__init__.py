"""Ground truth: the exact Bayes-optimal ARL policy by backward induction over belief states.

``solve_cached(task, rewards, transitions)`` returns a :class:`BayesSolution` (V* at every
reachable belief, Q* and the decision at any belief, exact forward evaluation on true
means); :class:`arlkit.exact.agent.BayesOptimalAgent` acts by it (its config, registered as
``bayes-optimal``, is the ``exact`` plugin's). Algorithm, reductions and limits: ``docs/exact.md``.
"""

from arlkit.exact.model import SUPPORTED, ExactModel, build_model
from arlkit.exact.solver import BayesSolution, ForwardResult, refuse_if_too_large, solve, solve_cached

__all__ = ["SUPPORTED", "ExactModel", "build_model", "BayesSolution", "ForwardResult", "solve", "solve_cached",
           "refuse_if_too_large"]
