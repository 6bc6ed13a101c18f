"""The experiment commands ``reproduce``, ``report``, ``experiment`` and ``tune``, registered
through the ``register_commands`` hook (their code is :mod:`arlkit.experiments.cli`)."""

from __future__ import annotations

from arlkit.hookspecs import hookimpl

__all__ = ["register_commands"]


@hookimpl
def register_commands(register):
    from arlkit.experiments import cli

    for name, add, handler, help_ in cli.COMMANDS:
        register(name, add, handler, help_)
