"""Built-in search planners (``bamcp``, ``bamcp++``) and their parts (expansions,
selection rules, backups, rollouts).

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

__all__ = ["ImmediateExpansion", "DelayedExpansion", "UCBSelection", "MinMaxSelection", "MeanBackup",
    "BellmanBackup", "QLearnerRollout", "EpisodicRollout", "RandomRollout", "BAMCPConfig",
    "BAMCPPlusPlusConfig", "BAMCPPaperConfig", "BAMCPPlusPlusPaperConfig", "register_agents",
    "register_expansions", "register_selections", "register_backups", "register_rollouts"]


@component("expansion", "immediate")
@attrs.frozen
class ImmediateExpansion:
    """BAMCP: expand a node on its second visit (one new node per simulation)."""

    def kernels(self, planner, task):
        return P.ExpansionKernels(P.immediate_ready, np.zeros(1))


@component("expansion", "delayed")
@attrs.frozen
class DelayedExpansion:
    """BAMCP++: a leaf collects k rollouts before it is expanded."""

    k: int = param(10, "rollouts a leaf collects before it is expanded", ge=1)

    def kernels(self, planner, task):
        return P.ExpansionKernels(P.delayed_ready, P.slot_vector(P.DelayedSlot, k=self.k))


@component("selection", "ucb")
@attrs.frozen
class UCBSelection:
    """UCB over (query, action): untried pairs first, then the argmax of Q + u sqrt(log N / n) (the paper)."""

    u: float = param(3.0, "UCB exploration constant, in units of return", ge=0.0)
    u_scale: str = param("none", "none: the same u at every node (the paper); depth: u times the share of "
                         "the search depth left, so exploration matches the shrinking range of returns",
                         choices=("none", "depth"))

    def kernels(self, planner, task):
        return P.SelectionKernels(P.ucb_select, P.slot_vector(P.UCBSlot, u=self.u,
                                                              by_depth=float(self.u_scale == "depth")))


@component("selection", "minmax")
@attrs.frozen
class MinMaxSelection:
    """Scale-free UCB: Q normalised by the range of values seen (MuZero, mctx's min-max transform), then
    the argmax of Q' + u_norm sqrt(log N / n), untried pairs first."""

    u_norm: float = param(0.5, "exploration constant on the normalised [0, 1] scale of Q", ge=0.0)
    range: str = param("depth", "the range that normalises Q: depth (every Q seen at the node's depth), tree "
                       "(every Q in the tree, MuZero) or siblings (the node's value and its edges' Q, mctx)",
                       choices=("depth", "tree", "siblings"))

    def kernels(self, planner, task):
        code = {"depth": P.MinMaxRange.DEPTH, "tree": P.MinMaxRange.TREE, "siblings": P.MinMaxRange.SIBLINGS}
        return P.SelectionKernels(P.minmax_select, P.slot_vector(P.MinMaxSlot, u=self.u_norm,
                                                                 range=float(code[self.range])))


@component("backup", "mean")
@attrs.frozen
class MeanBackup:
    """Every node and edge averages the returns sampled through it (BAMCP, the paper)."""

    def kernels(self, planner, task):
        return P.BackupKernels(P.mean_backup, np.zeros(1))


@component("backup", "bellman")
@attrs.frozen
class BellmanBackup:
    """A node is valued by its best edges, an edge by its net reward plus the discounted, visit-weighted
    values of its observation children (max or power-mean backups)."""

    power: float = param(0.0, "exponent p of the power mean that values a node from its edges' Q, weighted "
                         "by visits: 0 = the max (p = infinity), 1 = their mean, larger = nearer the max", ge=0.0)
    min_visits: int = param(1, "visits an edge needs before it counts in its node's value (a node with no "
                            "such edge keeps its mean return)", ge=1)

    def kernels(self, planner, task):
        power = np.inf if self.power == 0.0 else self.power
        return P.BackupKernels(P.bellman_backup, P.slot_vector(P.BellmanSlot, power=power,
                                                               min_visits=self.min_visits))


@component("rollout", "q-learner")
@attrs.frozen
class QLearnerRollout:
    """BAMCP: non-query actions by softmax over the real Q-learner Q_M (fixed during a search)."""

    temperature: float = param(0.1, "softmax temperature of the rollout policy", gt=0.0)

    def kernels(self, planner, task):
        params = P.slot_vector(P.RolloutSlot, temperature=self.temperature, learning_rate=0.0,
                               discount=planner.q_discount)
        return P.RolloutKernels(P.softmax_prepare, P.noop_begin, P.sample_prepared, P.noop_learn, params, 1)


@component("rollout", "episodic")
@attrs.frozen
class EpisodicRollout:
    """BAMCP++: each simulation trains its own copy Q_pi of Q_M on its queried steps (and, in
    regular RL, on its rollout's steps), acting by softmax."""

    temperature: float = param(0.1, "softmax temperature of the rollout policy", gt=0.0)
    rollout_lr: float = param(0.3, "learning rate of Q_pi within a simulation", gt=0.0, le=1.0)
    learn_from: str = param("queries", "what Q_pi (and Q_M) learn from: 'queries' (the paper: queried "
                            "rewards only) or 'estimates' (also every unqueried step, from the posterior-mean "
                            "reward the agent has paid for)", choices=("queries", "estimates"))

    def kernels(self, planner, task):
        params = P.slot_vector(P.RolloutSlot, temperature=self.temperature, learning_rate=self.rollout_lr,
                               discount=planner.q_discount)
        # planes: Q_pi, its cached cumulative softmax rows, and their validity flags
        return P.RolloutKernels(P.noop_prepare, P.episodic_begin, P.cached_softmax_choose, P.cached_q_learn,
                                params, 3, learn_unobserved=self.learn_from == "estimates")


@component("rollout", "random")
@attrs.frozen
class RandomRollout:
    """Uniformly random non-query actions."""

    def kernels(self, planner, task):
        params = P.slot_vector(P.RolloutSlot, temperature=1.0, learning_rate=0.0, discount=planner.q_discount)
        return P.RolloutKernels(P.noop_prepare, P.noop_begin, P.uniform_choose, P.noop_learn, params, 1)


@component("agent", "bamcp")
@attrs.frozen
class BAMCPConfig(SearchPlannerConfig):
    """BAMCP for ARL (Guez et al. 2012): root and lazy sampling (marginalised), UCB over (query, action)."""


def _slots(**parts):
    """The planner's part slots with the given defaults (the others keep the planner's): a
    part's name, or ``(name, {key: value})`` with this preset's defaults for that part's keys."""
    out = []
    for s in PLANNER_SLOTS:
        choice = parts.get(s.key, s.default)
        name, keys = (choice, {}) if isinstance(choice, str) else choice
        out.append(PartSlot(s.key, s.kind, name, s.help, tuple((k, str(v)) for k, v in keys.items())))
    return tuple(out)


# From the planner study (docs/quality.md): UCB's constant scaled by the depth left
# and Q_pi learning from posterior means on unqueried steps hold on every bandit horizon,
# where the paper's parts over-query at T = 50 and est alone delays its query at T = 15.
_PP_SLOTS = _slots(expansion="delayed", selection=("ucb", {"u_scale": "depth"}),
                   rollout=("episodic", {"learn_from": "estimates"}))
# The paper's parts, named one by one so that a later change of the planner's defaults
# (a study may pick another selection or backup rule) does not move these presets.
_PAPER_SLOTS = _slots(expansion="immediate", selection="ucb", backup="mean", rollout="q-learner")
_PAPER_PP_SLOTS = _slots(expansion="delayed", selection="ucb", backup="mean", rollout="episodic")


@component("agent", "bamcp++")
@attrs.frozen
class BAMCPPlusPlusConfig(SearchPlannerConfig):
    """BAMCP++ (the paper's Algorithm 1) with arlkit's defaults: delayed expansion, episodic rollouts that also learn from posterior means, UCB scaled by the depth left (bamcp++-paper is the paper's)."""

    part_slots = _PP_SLOTS


@component("agent", "bamcp-paper")
@attrs.frozen
class BAMCPPaperConfig(SearchPlannerConfig):
    """BAMCP as the paper ran it, pinned: immediate expansion, Q-learner rollouts, UCB, mean backup.

    Its parts and defaults never follow arlkit's own defaults for ``bamcp``, so a run recorded
    with this name means the same algorithm in every version (the paper-budget experiments
    use it)."""

    part_slots = _PAPER_SLOTS


@component("agent", "bamcp++-paper")
@attrs.frozen
class BAMCPPlusPlusPaperConfig(SearchPlannerConfig):
    """BAMCP++ as the paper's Algorithm 1, pinned: delayed expansion, episodic rollouts, UCB,
    mean backup, whatever arlkit's own ``bamcp++`` defaults become."""

    part_slots = _PAPER_PP_SLOTS


@hookimpl
def register_agents(register):
    for cls in (BAMCPConfig, BAMCPPlusPlusConfig, BAMCPPaperConfig, BAMCPPlusPlusPaperConfig):
        register(cls)


@hookimpl
def register_expansions(register):
    register(ImmediateExpansion)
    register(DelayedExpansion)


@hookimpl
def register_selections(register):
    register(UCBSelection)
    register(MinMaxSelection)


@hookimpl
def register_backups(register):
    register(MeanBackup)
    register(BellmanBackup)


@hookimpl
def register_rollouts(register):
    for cls in (QLearnerRollout, EpisodicRollout, RandomRollout):
        register(cls)
