"""The agent interface (in the spirit of POMDPs.jl): ``config.build(task, seed) -> Agent``.

An agent sees a :class:`~arlkit.TaskSpec` (the problem's structure) and the outcomes of its
own steps; it never sees the true :class:`~arlkit.ARLProblem` unless its config class sets
``needs_oracle = True`` (the optimal baselines).
"""

from __future__ import annotations

from typing import Any, NamedTuple


from arlkit.belief import Belief
from arlkit.compose import PartSlot
from arlkit.problem import TaskSpec

__all__ = ["Agent", "Decision", "BeliefAgentConfig", "build_belief", "belief_part_names", "resolve_for_task",
           "BELIEF_SLOTS"]


class Decision(NamedTuple):
    query: bool
    action: int


class Agent:
    """Base class for agents. Subclasses implement :meth:`action_info` and :meth:`observe`.

    ``action_info(t, state)`` returns the decision *and* its evidence (a dict: for planners
    the root Q-values and visits, the tree); :meth:`act` returns the same decision without
    the evidence and must not differ from it.
    """

    task: TaskSpec

    def act(self, t: int, state: int) -> Decision:
        return self.action_info(t, state)[0]

    def action_info(self, t: int, state: int) -> tuple[Decision, dict[str, Any]]:
        raise NotImplementedError

    def observe(self, t: int, state: int, decision: Decision, observed_reward: float | None,
                next_state: int, episode_end: bool) -> None:
        """Learn from one real step. ``observed_reward`` is ``None`` without a query."""

    def summary(self) -> dict[str, Any]:
        """Anything worth reporting at the end of a run (posterior means, learned Q...)."""
        return {}


BELIEF_SLOTS = (
    PartSlot("rewards", "belief", "auto", "reward belief: beta-bernoulli, categorical, known-rewards, or auto "
                                          "(known if the task reveals it, else categorical for categorical rewards, "
                                          "else beta-bernoulli)"),
    PartSlot("transitions", "belief", "auto", "transition belief: dirichlet, known-transitions, or auto"),
)


def belief_part_names(config, task: TaskSpec) -> dict[str, str]:
    """The belief each ``rewards``/``transitions`` part resolves to for ``task`` (``auto``:
    the known belief if the task reveals that part, else the conjugate prior: ``categorical``
    for categorical rewards, ``beta-bernoulli`` for Bernoulli ones)."""
    from arlkit.compose import part_name, resolved_parts

    parts = resolved_parts(config)
    rewards, transitions = part_name(parts["rewards"]), part_name(parts["transitions"])
    return {
        "rewards": rewards if rewards != "auto" else (
            "known-rewards" if task.known_reward_probs is not None
            else "categorical" if task.categorical_rewards else "beta-bernoulli"),
        "transitions": transitions if transitions != "auto" else (
            "known-transitions" if task.known_transitions is not None else "dirichlet"),
    }


def resolve_for_task(config, task: TaskSpec, registry=None):
    """``config`` with every part slot filled and each ``auto`` belief replaced by the belief
    it resolves to for ``task`` (:func:`belief_part_names`): the tree the agent is built from
    and that a run's record holds. A config without part slots, or already resolved, is
    returned as it is."""
    if not getattr(type(config), "part_slots", None):
        return config
    import attrs

    from arlkit.compose import AutoPart, resolved_parts

    if registry is None:
        from arlkit.registry import get_registry

        registry = get_registry()
    parts = resolved_parts(config, registry)
    auto = {key: part for key, part in parts.items() if isinstance(part, AutoPart)}
    if auto:
        names = belief_part_names(attrs.evolve(config, parts=parts), task)
        parts = parts.replace(**{key: part.choose(registry, names[key]) for key, part in auto.items()})
    return config if parts is getattr(config, "parts", None) else attrs.evolve(config, parts=parts)


def build_belief(registry, config, task: TaskSpec) -> Belief:
    """The belief of the ``rewards``/``transitions`` parts (``auto``: resolved for ``task``)."""
    from arlkit.errors import SpecError
    from arlkit.registry import build_component

    parts = resolve_for_task(config, task, registry).parts
    rconf, tconf = parts["rewards"], parts["transitions"]
    if getattr(rconf, "target", "rewards") != "rewards":
        raise SpecError(f"rewards={type(rconf).component_name} is a transition belief; use a reward belief")
    if getattr(tconf, "target", "transitions") != "transitions":
        raise SpecError(f"transitions={type(tconf).component_name} is a reward belief; use a transition belief")
    return Belief(build_component(rconf, task, registry=registry), build_component(tconf, task, registry=registry))


class BeliefAgentConfig:
    """Mixin for agent configs that keep a belief: adds the ``rewards``/``transitions`` parts."""

    part_slots = BELIEF_SLOTS

    @classmethod
    def from_spec_values(cls, values, registry):
        from arlkit.compose import parse_with_parts

        return parse_with_parts(cls, values, registry, owner=cls.component_name)
