"""Model-free ARL agents: a tabular epsilon-greedy Q-learner that learns from every step, plus
swappable query heuristics (``always``, ``never``, ``first-n``, ``mcch``; MCCH's one-episode
values are in :mod:`arlkit.modelfree.episode_values`), and the Section 3.2 pathology agents
(posterior sampling and optimism, which never query).

The components (agents ``q-learner``, ``first-n``, ``mcch``, ``psrl``, ``optimistic``;
query heuristics ``always``, ``never``, ``first-n``, ``mcch``) are registered by the
``modelfree`` and ``pathologies`` plugins; see ``docs/modelfree.md``.
"""

from arlkit.modelfree.heuristics import MCCH, AlwaysQuery, FirstN, NeverQuery, QueryHeuristic
from arlkit.modelfree.learner import QLearner, QLearnerAgent, optimistic_init_value

__all__ = ["QLearner", "QLearnerAgent", "optimistic_init_value", "QueryHeuristic", "AlwaysQuery",
           "NeverQuery", "FirstN", "MCCH"]
