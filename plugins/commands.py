"""The built-in subcommands ``run``, ``plugins``, ``bench`` and ``demo``, registered through
the ``register_commands`` hook exactly as a third-party plugin's commands are (their code is
:mod:`arlkit.cli`, one module each)."""

from __future__ import annotations

from arlkit.hookspecs import hookimpl

__all__ = ["register_commands"]


@hookimpl
def register_commands(register):
    from arlkit.cli import bench, demo, plugins, run

    register("run", run.add_run, run.cmd_run, "run one agent on one environment (one seed, or many)")
    register("plugins", plugins.add_plugins, plugins.cmd_plugins, "list every registered component by kind")
    register("bench", bench.add_arguments, bench.handle, "measure planner throughput, memory and the JIT speed-up")
    register("demo", demo.add_arguments, demo.handle,
             "the default job: a recorded BAMCP++ bandit run, explained, and a small Figure 4")
