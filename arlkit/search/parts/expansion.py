"""The built-in expansions' kernels: ``immediate`` (BAMCP) and ``delayed`` (BAMCP++)."""

from __future__ import annotations

from enum import IntEnum

from arlkit.search.parts.interface import EXPAND, ROLLOUT, kernel_jit

__all__ = ["DelayedSlot", "immediate_ready", "delayed_ready"]


class DelayedSlot(IntEnum):
    """``delayed``: ``K``, the rollouts a leaf collects before it is expanded."""

    K = 0


@kernel_jit
def immediate_ready(node_visits, depth, remaining, num_children, params):
    """BAMCP: a node is expanded from its second visit on (one new node per simulation)."""
    return EXPAND if node_visits >= 1 else ROLLOUT


@kernel_jit
def delayed_ready(node_visits, depth, remaining, num_children, params):
    """BAMCP++: a leaf first collects ``params[DelayedSlot.K]`` rollouts."""
    return EXPAND if node_visits >= params[DelayedSlot.K] else ROLLOUT
