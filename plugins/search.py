"""Built-in search planners (``bamcp``, ``bamcp++``) and their parts.

``bamcp++`` is only a preset: ``bamcp`` with ``expansion=delayed`` and ``rollout=episodic``.
``bamcp-paper`` and ``bamcp++-paper`` pin the paper's algorithms, whatever arlkit's defaults become.
"""

from __future__ import annotations

import attrs
import numpy as np

from arlkit.hookspecs import hookimpl
from arlkit.params import param
from arlkit.registry import component
from arlkit.search import parts as P
from arlkit.search.planner import PLANNER_SLOTS, SearchPlannerConfig
from arlkit.compose import PartSlot


@component("expansion", "immediate")
@attrs.frozen
class ImmediateExpansion:
    """BAMCP: expand a node on its second visit (one new node per simulation)."""

    def kernels(self, planner, task):
        return P.ExpansionKernels(P.immediate_ready, np.zeros(1))


@component("expansion", "delayed")
@attrs.frozen
class DelayedExpansion:
    """BAMCP++: a leaf collects k rollouts before UCB expands it."""

    k: int = param(10, "rollouts a leaf collects before it is expanded", ge=1)

    def kernels(self, planner, task):
        return P.ExpansionKernels(P.delayed_ready, np.array([float(self.k)]))


@component("rollout", "q-learner")
@attrs.frozen
class QLearnerRollout:
    """BAMCP: non-query actions by softmax over the real Q-learner Q_M (fixed during a search)."""

    temperature: float = param(0.1, "softmax temperature of the rollout policy", gt=0.0)

    def kernels(self, planner, task):
        params = np.array([self.temperature, 0.0, planner.q_discount])
        return P.RolloutKernels(P.softmax_prepare, P.noop_begin, P.sample_prepared, P.noop_learn, params, 1)


@component("rollout", "episodic")
@attrs.frozen
class EpisodicRollout:
    """BAMCP++: each simulation trains its own copy Q_pi of Q_M on its queried steps (and, in
    regular RL, on its rollout's steps), acting by softmax."""

    temperature: float = param(0.1, "softmax temperature of the rollout policy", gt=0.0)
    rollout_lr: float = param(0.3, "learning rate of Q_pi within a simulation", gt=0.0, le=1.0)

    def kernels(self, planner, task):
        params = np.array([self.temperature, self.rollout_lr, planner.q_discount])
        return P.RolloutKernels(P.noop_prepare, P.episodic_begin, P.softmax_choose, P.q_learn, params, 1)


@component("rollout", "random")
@attrs.frozen
class RandomRollout:
    """Uniformly random non-query actions."""

    def kernels(self, planner, task):
        return P.RolloutKernels(P.noop_prepare, P.noop_begin, P.uniform_choose, P.noop_learn, np.zeros(3), 1)


@component("agent", "bamcp")
@attrs.frozen
class BAMCPConfig(SearchPlannerConfig):
    """BAMCP for ARL (Guez et al. 2012): root and lazy sampling (marginalised), UCB over (query, action)."""


_PP_SLOTS = tuple(
    PartSlot(s.key, s.kind, {"expansion": "delayed", "rollout": "episodic"}.get(s.key, s.default), s.help)
    for s in PLANNER_SLOTS)


@component("agent", "bamcp++")
@attrs.frozen
class BAMCPPlusPlusConfig(SearchPlannerConfig):
    """BAMCP++ (the paper's Algorithm 1): BAMCP with delayed expansion and episodic rollouts."""

    part_slots = _PP_SLOTS


@component("agent", "bamcp-paper")
@attrs.frozen
class BAMCPPaperConfig(SearchPlannerConfig):
    """BAMCP as the paper ran it, pinned: immediate expansion, Q-learner rollouts, UCB, mean backup.

    Its parts and defaults never follow arlkit's own defaults for ``bamcp``, so a run recorded
    with this name means the same algorithm in every version (the paper-budget experiments
    use it)."""


@component("agent", "bamcp++-paper")
@attrs.frozen
class BAMCPPlusPlusPaperConfig(SearchPlannerConfig):
    """BAMCP++ as the paper's Algorithm 1, pinned: delayed expansion, episodic rollouts, UCB,
    mean backup, whatever arlkit's own ``bamcp++`` defaults become."""

    part_slots = _PP_SLOTS


@hookimpl
def register_agents(register):
    for cls in (BAMCPConfig, BAMCPPlusPlusConfig, BAMCPPaperConfig, BAMCPPlusPlusPaperConfig):
        register(cls)


@hookimpl
def register_expansions(register):
    register(ImmediateExpansion)
    register(DelayedExpansion)


@hookimpl
def register_rollouts(register):
    for cls in (QLearnerRollout, EpisodicRollout, RandomRollout):
        register(cls)
