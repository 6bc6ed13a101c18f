"""The observer interface: watching a run without changing it.

A runner calls ``on_run_start``, ``on_decision`` (with the agent's evidence), ``on_step`` and
``on_run_end``; if the run fails or is interrupted instead (an exception, Ctrl-C), it calls
``on_run_abort``, where an observer that writes a file discards its partial output. A search
planner additionally calls ``on_search_chunk`` between chunks of simulations, handing over
the flat tree arrays and root statistics; with no observer attached the planner runs its
simulations in compiled chunks of about 0.1 s (so that Ctrl-C is seen) and nothing is copied.
Every method is optional: subclass :class:`Observer` and override what you need.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Observer", "StepRecord"]

import attrs


@attrs.frozen
class StepRecord:
    """One real step: ``t``, ``state``, ``query``, ``action``, ``reward`` (earned),
    ``observed_reward`` (``None`` without a query), ``next_state``, ``episode_end`` and
    ``return_so_far`` (earned rewards minus query costs up to and including this step)."""

    t: int
    state: int
    query: bool
    action: int
    reward: float
    observed_reward: float | None
    next_state: int
    episode_end: bool
    return_so_far: float


class Observer:
    """Base observer: every hook does nothing."""

    #: Simulations between ``on_search_chunk`` calls (``0``: only once, after the search).
    chunk_sims: int = 0

    def on_run_start(self, info: dict[str, Any]) -> None:
        pass

    def on_search_chunk(self, t: int, sims_done: int, tree, root: dict[str, Any]) -> None:
        pass

    def on_decision(self, t: int, state: int, decision, info: dict[str, Any]) -> None:
        pass

    def on_step(self, record: StepRecord, agent) -> None:
        pass

    def on_run_end(self, result) -> None:
        pass

    def on_run_abort(self) -> None:
        """The run raised (bad input, a plugin's failure, Ctrl-C) before ``on_run_end``."""
