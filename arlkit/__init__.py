"""arlkit: planning for Active Reinforcement Learning.

The public API is what ``__all__`` lists; modules and names starting with ``_`` are private.
"""

from arlkit import _numba_cache

_numba_cache.install()  # before any cached kernel is first called: a damaged cache file is a miss

from arlkit.agents.base import Agent, Decision  # noqa: E402
from arlkit.belief import Belief, RewardBelief, TransitionBelief
from arlkit.errors import ArlkitError, ConfigError, SpecError
from arlkit.observers import Observer, StepRecord
from arlkit.params import param
from arlkit.problem import ARLProblem, TaskSpec
from arlkit.registry import component, get_registry
from arlkit.runner import RunResult, run
from arlkit.hookspecs import hookimpl
# arlkit.evaluate is the function; its module is arlkit.evaluation (the command: arlkit.cli.evaluate).
from arlkit.evaluation import Comparison, EvaluateResult, evaluate, evaluate_agents

__version__ = "0.1.0"

__all__ = [
    "ARLProblem", "TaskSpec", "Agent", "Decision", "Belief", "RewardBelief", "TransitionBelief",
    "ArlkitError", "ConfigError", "SpecError", "Observer", "StepRecord", "param", "component",
    "get_registry", "hookimpl", "run", "RunResult", "make_problem", "make_agent_config", "evaluate",
    "EvaluateResult", "evaluate_agents", "Comparison",
]


def make_problem(spec, *, episodes=None, steps=None, cost=None) -> ARLProblem:
    """Build an environment from a spec such as ``"late-fork:n=4"`` (or from its config, already
    parsed: a command parses each spec once), with its horizon or query cost changed when given
    (what ``--episodes``, ``--steps`` and ``--cost`` do); a plugin's failure to build is one
    line naming it."""
    from arlkit.registry import build_component

    reg = get_registry()
    config = reg.config("environment", spec) if isinstance(spec, str) else spec
    problem = build_component(config, registry=reg)
    if episodes is not None or steps is not None or cost is not None:
        problem = problem.with_horizon(episodes=episodes, steps=steps, query_cost=cost)
    return problem


def make_agent_config(spec: str):
    """Parse an agent spec such as ``"bamcp++:sims=20000"`` into its validated config."""
    return get_registry().config("agent", spec)
