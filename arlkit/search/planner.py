"""The search planner's configuration and its composition: BAMCP and BAMCP++ are compositions
of its parts.

``SearchPlannerConfig.build(task, seed)`` composes the planner once: it takes the expansion,
selection, backup, rollout and belief parts from its resolved tree, type-checks their kernels
(:mod:`arlkit.search.validate`) and hands them, as one :class:`arlkit.search.slots.PartKernels`,
to the agent (:class:`arlkit.search.search_agent.SearchPlanner`), which binds them into one
compiled kernel (:mod:`arlkit.search.composed`). Each real step then runs that kernel in chunks
of bounded wall time, so that Ctrl-C is seen within a fraction of a second whatever ``sims``
is, and observers can watch between chunks. With ``threads=N`` it runs N trees at once, one per
thread, and merges their roots (:mod:`arlkit.search.lanes`). Plugins are consulted only at
composition time, never per simulation.
"""

from __future__ import annotations

import attrs
import numpy as np

from arlkit.agents.base import BELIEF_SLOTS, build_belief, resolve_for_task
from arlkit.compose import Parts, PartSlot, parse_with_parts, part_name, parts_field
from arlkit.errors import ConfigError
from arlkit.limits import MAX_NODE_VISITS, check_array
from arlkit.params import param, shown
from arlkit.search.decision import DECISIONS
from arlkit.search.lanes import available_cores, tree_seed
from arlkit.search.search_agent import CHUNK_SECONDS, FIRST_CHUNK_TRANSITIONS, MAX_SIMS, SearchPlanner
from arlkit.search.slots import KERNELS_TUPLES, PART_KINDS, belief_slot, part_kernels, slots_of, tuple_shape
from arlkit.search.validate import validate_kernel

__all__ = ["SearchPlannerConfig", "SearchPlanner", "PLANNER_SLOTS", "MAX_SIMS", "MAX_THREADS", "CHUNK_SECONDS",
           "FIRST_CHUNK_TRANSITIONS", "available_cores", "tree_seed"]
# The agent and its lanes live in their own modules; their public names stay importable from here.

PLANNER_SLOTS = (
    PartSlot("expansion", "expansion", "immediate", "tree expansion part: immediate (BAMCP) or delayed (BAMCP++)"),
    # The paper's ucb (u = 3). bamcp++ sets its own u_scale=depth (plugins/search.py) from the
    # planner study (benchmarks/planner_study.py; docs/quality.md); bamcp keeps the
    # paper's rule, which Double-Loop prefers; scale-free minmax loses on Late Fork and at T = 10.
    PartSlot("selection", "selection", "ucb", "selection rule: ucb (the paper; the default) or minmax (scale-free)"),
    PartSlot("backup", "backup", "mean", "backup rule: mean of returns (the paper) or bellman"),
    PartSlot("rollout", "rollout", "q-learner", "rollout part: q-learner (BAMCP), episodic (BAMCP++) or random"),
) + BELIEF_SLOTS

#: The largest ``threads``: trees (and threads) per search.
MAX_THREADS = 256


@attrs.frozen
class SearchPlannerConfig:
    """Monte-Carlo tree search over the Bayes-adaptive ARL problem (BAMCP-style).

    Fields (spec keys), with defaults:
        sims: simulations per real step (10000; at most 10^8).
        depth: maximum search depth in steps; 0 = to the end of the horizon (with a
            discount below 1: until discount^depth < 0.01).
        decision: how the root's statistics choose the real (query, action): ``max-q``
            (the highest Q, ties to the more visited; the paper), ``max-visits`` (the most
            visited, ties to the higher Q) or ``lcb`` (the highest ``Q - lcb_z * SE``).
        lcb_z: standard errors subtracted by ``decision=lcb`` (1.0).
        q_lr: learning rate of the real Q-learner Q_M (0.1).
        q_discount: discount of Q_M and of rollout Q-learning (0.95).
        q_init: initial value of every Q_M entry (0.0).
        max_nodes: bound on tree nodes; at the bound the search stops early (info says so).
        capacity: initial tree capacity in nodes; it doubles when full (4096).
        reuse: start each search from the previous tree's subtree below the real step's
            (query, action, observation) instead of an empty tree (False, as the paper).
        debug: compile the search with index checks and check the invariants a backup must
            keep (every node and edge on the path counted once, finite values) (False;
            ``ARLKIT_DEBUG=1`` turns it on for every planner). What every part returns (an
            action, an edge, a ``ready`` code) is checked in every build.
        threads: root parallelisation (1): ``N`` independent trees from the same root
            belief, searched at the same time on ``N`` threads, ``sims`` split between them
            and their root statistics merged (:func:`arlkit.search.tree.merged_root`);
            ``auto`` is the number of cores this process may use. See :meth:`SearchPlanner.action_info`.
    Parts (spec keys ``expansion``, ``selection``, ``backup``, ``rollout``, ``rewards``,
    ``transitions``) and their keys (``u``, ``u_scale``, ``k``, ``temperature``, ...) are
    listed by ``arlkit plugins``.
    """

    part_slots = PLANNER_SLOTS
    sims: int = param(10_000, "simulations per real step", ge=1, le=MAX_SIMS,
                      why="more would take minutes to hours per real step")
    depth: int = param(0, "maximum search depth (0: to the horizon)", ge=0)
    decision: str = param("max-q", "the real step from the root's edges: max-q (highest Q, the paper), "
                          "max-visits (most visited) or lcb (highest Q - lcb_z * SE)", choices=DECISIONS)
    lcb_z: float = param(1.0, "standard errors subtracted from Q by decision=lcb", ge=0.0)
    q_lr: float = param(0.1, "learning rate of the real Q-learner Q_M", gt=0.0, le=1.0)
    q_discount: float = param(0.95, "discount of Q_M and of rollout Q-learning", ge=0.0, le=1.0)
    q_init: float = param(0.0, "initial value of Q_M")
    max_nodes: int = param(5_000_000, "bound on tree nodes (memory); the search stops early there", ge=2)
    capacity: int = param(4096, "initial tree capacity (doubles when full)", ge=2)
    reuse: bool = param(False, "keep the subtree of the real step's outcome as the next search's start")
    debug: bool = param(False, "check every index, and that the backup counts each visit and keeps values finite "
                        "(slower)")
    threads: int | None = param(1, "independent trees searched in parallel, sims split between them "
                                "(auto: the cores this process may use)", kind=int, ge=1, le=MAX_THREADS,
                                optional=True, why="one thread per tree; more threads than cores only add overhead")
    parts: Parts = parts_field()

    @classmethod
    def from_spec_values(cls, values, registry):
        return parse_with_parts(cls, values, registry, owner=cls.component_name)

    def build(self, task, seed, oracle=None, registry=None):
        from arlkit.registry import build_component, get_registry

        registry = registry or get_registry()
        if self.reuse and self.sims * task.horizon > MAX_NODE_VISITS:
            raise ConfigError(f"{self.component_name}: with reuse=true, sims * horizon = {self.sims:,} * "
                              f"{task.horizon:,} could count more than the {MAX_NODE_VISITS:,} visits a tree node "
                              "holds (arlkit.limits.MAX_NODE_VISITS: a reused subtree keeps its visits); lower "
                              "sims or set reuse=false")
        config = resolve_for_task(self, task, registry)
        kernels = {}
        names = {}
        for kind in PART_KINDS:
            part = config.parts[kind]
            name = part_name(part)
            comp = registry.get(kind, name)
            kernels[kind] = build_component(part, config, task, registry=registry, method="kernels")
            _check_kernels_tuple(kernels[kind], kind, name, comp.plugin, task)
            wants = getattr(kernels[kind], "wants_belief", False)
            for slot in slots_of(kind):
                validate_kernel(getattr(kernels[kind], slot.name), slot.name, kind=kind, part=name,
                                plugin=comp.plugin, belief=bool(wants) and bool(slot.belief_args))
            names[kind] = (name, comp.plugin)
        belief = build_belief(registry, config, task)
        return SearchPlanner(config, task, seed, belief, part_kernels(kernels), names)


def _check_kernels_tuple(built, slot: str, name: str, plugin: str, task) -> None:
    """Refuse, naming the part's own plugin, a ``kernels()`` result the planner cannot bind: not
    its kind's named tuple (a rollout returning ``SelectionKernels``, say), a parameter vector that
    is not a 1-D array of numbers, or a rollout's ``planes`` that is not an int >= 0."""
    cls, shape = KERNELS_TUPLES[slot], tuple_shape(slot)
    where = f"{slot} {name!r} (plugin {plugin!r}): kernels()"
    if not isinstance(built, cls):
        got = type(built).__name__
        raise ConfigError(f"{where} returned {'a ' + repr(got) if built is not None else 'None'}; a {slot} part "
                          f"returns arlkit.search.parts.{shape}")
    try:
        vector = np.asarray(built.params, dtype=np.float64)
    except (TypeError, ValueError):
        vector = None
    if vector is None or vector.ndim != 1:
        raise ConfigError(f"{where} returned params {shown(built.params)}; params must be a 1-D float64 array "
                          "(arlkit.search.parts.slot_vector builds one)")
    if belief_slot(slot) is not None and not isinstance(built.wants_belief, (bool, np.bool_)):
        raise ConfigError(f"{where} returned wants_belief={shown(built.wants_belief)}; wants_belief must be "
                          "True or False")
    if slot == "rollout":
        planes = built.planes
        if isinstance(planes, (bool, np.bool_)) or not isinstance(planes, (int, np.integer)) or planes < 0:
            raise ConfigError(f"{where} returned planes={shown(planes)}; planes (of the rollout's workspace "
                              "float64[planes, S, A]) must be an integer >= 0")
        check_array(f"{slot} {name!r}", "its workspace [planes, S, A]",
                    (max(1, planes), task.num_states, task.max_actions))
