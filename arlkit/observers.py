"""The observer interface: watching a run without changing it.

A runner calls ``on_run_start``, ``on_decision`` (with the agent's evidence, built only when an
attached observer wants it: :attr:`Observer.wants_evidence`), ``on_step`` and ``on_run_end``; if
the run fails or is interrupted instead (an exception, Ctrl-C), it calls ``on_run_abort``, where
an observer that writes a file discards its partial output. A search planner additionally calls
``on_search_chunk`` between chunks of simulations, handing over the flat tree arrays and root
statistics; with no observer attached the planner runs its simulations in compiled chunks of
about 0.1 s (so that Ctrl-C is seen) and nothing is copied.
Every method is optional: subclass :class:`Observer` and override what you need.

Observers are isolated from each other and from the run (:class:`ObserverSet`): one that
raises is one line naming it and its plugin. By default (``on_error="stop"``, the CLI's
``--observer-errors=stop``) the run stops there with exit status 2, after every other
observer got its ``on_run_end`` with the steps done so far, so nothing they wrote is lost;
with ``"warn"`` the failing observer is dropped with a one-line warning and the run goes on.
"""

from __future__ import annotations

import sys
import weakref
from typing import Any, Iterable

__all__ = ["Observer", "StepRecord", "ObserverSet", "ObserverError", "OBSERVER_ERRORS", "label_observer",
           "observer_label"]

import attrs

from arlkit.errors import ArlkitError

#: What a run does when an observer raises: stop (exit 2) or warn and go on without it.
OBSERVER_ERRORS = ("stop", "warn")

_labels: "weakref.WeakKeyDictionary[Any, str]" = weakref.WeakKeyDictionary()


def label_observer(observer, label: str) -> None:
    """Remember how messages name ``observer`` (``observer 'rerun' (plugin 'viewer')``);
    :func:`arlkit.registry.build_component` does this for every observer it builds."""
    try:
        _labels[observer] = label
    except TypeError:  # not weak-referenceable: messages fall back to its class name
        pass


def observer_label(observer) -> str:
    """How messages name ``observer``: its component and plugin, else its class."""
    try:
        label = _labels.get(observer)
    except TypeError:
        label = None
    return label or f"observer {type(observer).__name__!r}"


class ObserverError(ArlkitError):
    """An observer raised; the message names it, its plugin, the method and the reason."""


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

    #: Whether ``on_decision`` needs the agent's evidence. The runner asks the agent for it
    #: (``action_info``, which copies the planner's state each step) only when an attached
    #: observer wants it, and otherwise calls the cheaper ``act`` and no ``on_decision``; an
    #: observer that sets this to False reads what it needs from ``on_step``'s record and agent.
    wants_evidence: bool = True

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


class ObserverSet:
    """The observers of one run, each call isolated: ``call(method, *args)`` calls ``method``
    on every active observer; one that raises (anything but ``KeyboardInterrupt``) is
    dropped, and then ``on_error="stop"`` raises :class:`ObserverError` (after the other
    observers of this call ran) while ``"warn"`` prints one warning line and goes on.
    Iterating yields the active observers."""

    def __init__(self, observers: Iterable = (), on_error: str = "stop"):
        if on_error not in OBSERVER_ERRORS:
            raise ArlkitError(f"observer errors must be one of {', '.join(OBSERVER_ERRORS)}, got {on_error!r}")
        self.active = list(observers)
        self.on_error = on_error
        self.failures: list[str] = []  # one line per observer that failed

    def __iter__(self):
        return iter(list(self.active))

    def __len__(self):
        return len(self.active)

    def __bool__(self):
        return bool(self.active)

    def call(self, method: str, *args, stop: bool | None = None) -> None:
        """``stop`` overrides ``on_error`` for this call (``False``: while closing the others)."""
        from arlkit.errors import exception_line

        first = None
        for ob in list(self.active):
            try:
                getattr(ob, method)(*args)
            except KeyboardInterrupt:
                raise
            except BaseException as err:  # SystemExit too: an observer must not end the command
                self.active.remove(ob)
                text = f"{observer_label(ob)} failed in {method}: {exception_line(err)}"
                self.failures.append(text)
                if (self.on_error == "stop") if stop is None else stop:
                    first = first or text
                else:
                    print(f"arlkit: warning: {text}; the run goes on without it", file=sys.stderr)
        if first is not None:
            raise ObserverError(first)
