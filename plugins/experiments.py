"""The experiment commands ``reproduce``, ``report``, ``experiment`` and ``tune``, registered
through the ``register_commands`` hook (their code is :mod:`arlkit.cli.experiments`)."""

from __future__ import annotations

from arlkit.hookspecs import hookimpl

__all__ = ["register_commands"]


@hookimpl
def register_commands(register):
    from arlkit.cli import experiments

    for name, add, handler, help_ in experiments.COMMANDS:
        register(name, add, handler, help_)
