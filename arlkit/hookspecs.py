"""The plugin hooks. Each hook receives a ``register`` callback and calls it once per
thing it contributes: a component class, or (``register_commands``) a subcommand.

A component class is an attrs configuration class decorated with
:func:`arlkit.registry.component`, which gives it a kind and a name. Hooks run once,
when the registry is built; nothing here is called while a planner searches.
"""

import pluggy

__all__ = ["hookspec", "hookimpl", "HOOK_KINDS", "COMMAND_HOOK"]

hookspec = pluggy.HookspecMarker("arlkit")
hookimpl = pluggy.HookimplMarker("arlkit")

#: Which component kind each hook registers.
HOOK_KINDS = {
    "register_environments": "environment",
    "register_beliefs": "belief",
    "register_agents": "agent",
    "register_expansions": "expansion",
    "register_rollouts": "rollout",
    "register_selections": "selection",
    "register_backups": "backup",
    "register_query_heuristics": "query-heuristic",
    "register_observers": "observer",
    "register_report_recorders": "report-recorder",
}

#: The hook that registers subcommands (not a component kind: it registers functions).
COMMAND_HOOK = "register_commands"


@hookspec
def register_environments(register):
    """Register environment configs; ``config.build()`` returns an :class:`arlkit.ARLProblem`."""


@hookspec
def register_beliefs(register):
    """Register belief-model configs for rewards or transitions; ``config.build(task)``
    returns a :class:`arlkit.belief.RewardBelief` or :class:`arlkit.belief.TransitionBelief`."""


@hookspec
def register_agents(register):
    """Register agent configs; ``config.build(task, seed, oracle=None)`` returns an
    :class:`arlkit.agents.Agent`. ``oracle`` is the true problem, given only to agents
    whose class sets ``needs_oracle = True`` (baselines such as ``optimal``)."""


@hookspec
def register_expansions(register):
    """Register tree-expansion parts for the search planner (see :mod:`arlkit.search.parts`)."""


@hookspec
def register_rollouts(register):
    """Register rollout-policy parts for the search planner (see :mod:`arlkit.search.parts`)."""


@hookspec
def register_selections(register):
    """Register selection rules for the search planner: which (query, action) edge a
    simulation follows at a node (see :mod:`arlkit.search.parts` and docs/plugins.md)."""


@hookspec
def register_backups(register):
    """Register backup rules for the search planner: how a simulation's return updates the
    values along its path (see :mod:`arlkit.search.parts` and docs/plugins.md)."""


@hookspec
def register_query_heuristics(register):
    """Register query heuristics for model-free learners (see :mod:`arlkit.modelfree`)."""


@hookspec
def register_observers(register):
    """Register observers that watch a planner between chunks of simulations
    (see :mod:`arlkit.observers`)."""


@hookspec
def register_report_recorders(register):
    """Register report recorders: ``config.build().record(path, name, outputs)`` writes an
    experiment report's numbers (``outputs``: report kind -> its data, as in ``report.json``)
    to ``path``, a file named after the experiment with the class's ``file_suffix`` (see
    :mod:`arlkit.experiments.report`). The viewer plugin registers ``rerun``."""


@hookspec
def register_commands(register):
    """Register ``arlkit`` subcommands: call ``register(name, add_arguments, handler, help)``
    once per command (as llm's ``register_commands`` does). ``add_arguments(parser)`` adds the
    command's flags to its argparse parser; ``handler(args)`` runs it and returns the exit
    status (``0`` or ``None``: success). A handler refuses bad input by raising
    :class:`arlkit.ArlkitError` (printed as one line, exit 2). ``help`` is the one-line
    summary ``arlkit --help`` shows. Names are lower-case words joined by ``-``; a name
    already taken fails the plugin. The built-in commands (``run``, ``plugins``, ``bench``,
    ``demo``, ``evaluate``, ``reproduce``, ``report``, ``experiment``, ``tune``, and the
    viewer's ``view`` and ``compare``) are registered through this hook by built-in plugins."""
