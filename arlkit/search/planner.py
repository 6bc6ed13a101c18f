"""The search planner agent: BAMCP and BAMCP++ are compositions of its parts.

``SearchPlannerConfig.build(task, seed)`` composes the planner once: it resolves the
expansion, selection, backup, rollout and belief parts through the registry, type-checks
their kernels (:mod:`arlkit.search.validate`) and binds them into one compiled kernel
(:mod:`arlkit.search.composed`). Each real step then runs that kernel in chunks of bounded
wall time, so that Ctrl-C is seen within a fraction of a second whatever ``sims`` is, and
observers can watch between chunks. Plugins are consulted only at composition time, never
per simulation.
"""

from __future__ import annotations

import math
import os
import time

import attrs
import numpy as np

from arlkit.agents.base import BELIEF_SLOTS, Agent, Decision, build_belief
from arlkit.belief import CategoricalRewardBelief
from arlkit.compose import PartSlot, parse_with_parts, resolved_parts
from arlkit.errors import ArlkitError, ConfigError
from arlkit.limits import MAX_NODE_VISITS, check_array
from arlkit.observers import ObserverSet
from arlkit.params import param, shown
from arlkit.search import kernel as K
from arlkit.search.parts import BackupKernels, ExpansionKernels, RolloutKernels, SelectionKernels
from arlkit.search.composed import composed_kernel
from arlkit.search.tree import SearchTree
from arlkit.search.validate import validate_kernel

__all__ = ["SearchPlannerConfig", "SearchPlanner", "PLANNER_SLOTS", "MAX_SIMS", "CHUNK_SECONDS",
           "FIRST_CHUNK_TRANSITIONS"]

PLANNER_SLOTS = (
    PartSlot("expansion", "expansion", "immediate", "tree expansion part: immediate (BAMCP) or delayed (BAMCP++)"),
    # The paper's ucb (u = 3). bamcp++ sets its own u_scale=depth (plugins/search.py) from the
    # planner study (benchmarks/planner_study.py; docs/quality.md); bamcp keeps the
    # paper's rule, which Double-Loop prefers; scale-free minmax loses on Late Fork and at T = 10.
    PartSlot("selection", "selection", "ucb", "selection rule: ucb (the paper; the default) or minmax (scale-free)"),
    PartSlot("backup", "backup", "mean", "backup rule: mean of returns (the paper) or bellman"),
    PartSlot("rollout", "rollout", "q-learner", "rollout part: q-learner (BAMCP), episodic (BAMCP++) or random"),
) + BELIEF_SLOTS

#: The largest ``sims``: at the fastest measured rate (about 750,000 simulations a second on
#: the bandit) 10^8 simulations already take over two minutes per real step, on larger tasks hours.
MAX_SIMS = 10**8

#: Target wall time of one compiled call: Python sees Ctrl-C (and observers run) between calls.
CHUNK_SECONDS = 0.1
#: Simulated transitions the first compiled call of a planner may take, before any call has
#: been timed (a simulation takes at most the search depth in transitions). A fixed count of
#: simulations was not bounded in time: 256 simulations to a depth of 10^7 steps ran 215 s
#: before Ctrl-C was seen. At the slowest rate measured (about 5 million transitions a second
#: on a busy machine) this is about 13 ms.
FIRST_CHUNK_TRANSITIONS = 65_536

DECISIONS = ("max-q", "max-visits", "lcb")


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
    parts: dict = attrs.field(factory=dict, repr=False)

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
        parts = resolved_parts(self)
        kernels = {}
        for slot in ("expansion", "selection", "backup", "rollout"):
            choice = parts[slot]
            comp = registry.get(slot, choice.name)
            kernels[slot] = build_component(choice.config(registry), self, task, registry=registry, method="kernels")
            _check_kernels_tuple(kernels[slot], slot, choice.name, comp.plugin, task)
            for fn_slot in _KERNEL_SLOTS[slot]:
                validate_kernel(getattr(kernels[slot], fn_slot), fn_slot, kind=slot, part=choice.name,
                                plugin=comp.plugin)
        belief = build_belief(registry, self, task)
        names = {slot: (parts[slot].name, registry.get(slot, parts[slot].name).plugin) for slot in kernels}
        return SearchPlanner(self, task, seed, belief, kernels, names)


_KERNEL_SLOTS = {"expansion": ("ready",), "selection": ("select",), "backup": ("backup",),
                 "rollout": ("prepare", "begin", "choose", "learn")}

#: What each part kind's ``kernels()`` returns, and its fields as the error message shows them.
_KERNELS_TUPLE = {"expansion": (ExpansionKernels, "ExpansionKernels(ready, params)"),
                  "selection": (SelectionKernels, "SelectionKernels(select, params)"),
                  "backup": (BackupKernels, "BackupKernels(backup, params)"),
                  "rollout": (RolloutKernels, "RolloutKernels(prepare, begin, choose, learn, params, planes, "
                                              "learn_unobserved=False)")}


def _check_kernels_tuple(built, slot: str, name: str, plugin: str, task) -> None:
    """Refuse, naming the part's own plugin, a ``kernels()`` result the planner cannot bind: not
    its kind's named tuple (a rollout returning ``SelectionKernels``, say), a parameter vector that
    is not a 1-D array of numbers, or a rollout's ``planes`` that is not an int >= 0."""
    cls, shape = _KERNELS_TUPLE[slot]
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
    if slot == "rollout":
        planes = built.planes
        if isinstance(planes, (bool, np.bool_)) or not isinstance(planes, (int, np.integer)) or planes < 0:
            raise ConfigError(f"{where} returned planes={shown(planes)}; planes (of the rollout's workspace "
                              "float64[planes, S, A]) must be an integer >= 0")
        check_array(f"{slot} {name!r}", "its workspace [planes, S, A]",
                    (max(1, planes), task.num_states, task.max_actions))


def debug_enabled(config) -> bool:
    return bool(config.debug) or os.environ.get("ARLKIT_DEBUG", "0") not in ("", "0")


class SearchPlanner(Agent):
    """A composed planner. ``action_info`` returns the decision and its evidence:
    ``root_q`` ``[2, A]`` (NaN: untried), ``root_q_se`` ``[2, A]`` (standard error of each
    root Q; NaN below 2 visits), ``root_visits`` ``[2, A]``, ``sims``, ``transitions``,
    ``num_nodes``, ``tree`` (this step's :class:`SearchTree`), ``search_s``,
    ``stopped_early``, ``q_m`` ``[S, A]``, ``reward_means`` and ``reward_sd`` ``[S, A]`` (the
    belief's posterior, as the decision used it), ``max_depth``,
    ``reused_nodes``, ``chunks`` (compiled calls the search took). :meth:`act` makes the same
    decision without building any of it; after either, ``stopped_early`` says whether the last
    search stopped at the node bound."""

    def __init__(self, config: SearchPlannerConfig, task, seed, belief, kernels: dict, part_names: dict):
        """``part_names``: each part slot's ``(component name, plugin name)``."""
        self.config = config
        self.task = task
        self.belief = belief
        self.expansion = kernels["expansion"]
        self.selection = kernels["selection"]
        self.backup = kernels["backup"]
        self.rollout = kernels["rollout"]
        self.part_names = {slot: f"{name} (plugin {plugin})" for slot, (name, plugin) in part_names.items()}
        self._part_who = {slot: f"{slot} {name!r} (plugin {plugin!r})" for slot, (name, plugin) in part_names.items()}
        self.rng = np.random.default_rng(seed)
        S, A = task.num_states, task.max_actions
        self.q_m = np.full((S, A), float(config.q_init))
        self.ws = np.zeros((max(1, self.rollout.planes), S, A))
        self.observers = ObserverSet()
        self._capacity = config.capacity
        self._num_actions = task.num_actions.astype(np.int64)
        self._cost = float(task.query_cost)  # the task view already says 0 for regular RL
        self._debug = debug_enabled(config)
        self._categorical = isinstance(belief.rewards, CategoricalRewardBelief)
        self._kernel = composed_kernel(
            {"ready": self.expansion.ready, "select": self.selection.select, "backup": self.backup.backup,
             "begin": self.rollout.begin, "choose": self.rollout.choose, "learn": self.rollout.learn},
            debug=self._debug, categorical=self._categorical)
        self._params = K.PartParams(*(np.ascontiguousarray(p, dtype=np.float64) for p in (
            self.expansion.params, self.selection.params, self.backup.params, self.rollout.params)))
        self._chunk = 256  # simulations per compiled call, adapted to take about CHUNK_SECONDS
        self._chunk_timed = False  # whether _chunk comes from a timed call (else it is bounded by transitions)
        self.max_chunk = MAX_SIMS  # an upper bound on it (tests set it to show chunking changes nothing)
        self._last = None  # the last search's tree, kept only with reuse
        self._reused = None  # the subtree the next search starts from
        self.stopped_early = False  # the last search stopped at the node bound max_nodes

    def attach_observers(self, observers):
        """``observers``: an :class:`~arlkit.observers.ObserverSet` (the runner's, whose error
        policy then applies between chunks too) or a plain list (isolated, stopping on error)."""
        self.observers = observers if isinstance(observers, ObserverSet) else ObserverSet(observers)

    def _max_depth(self, t: int) -> int:
        remaining = self.task.horizon - t
        depth = remaining
        if self.config.depth > 0:
            depth = min(depth, self.config.depth)
        elif self.task.discount < 1.0:
            depth = min(depth, int(math.ceil(math.log(0.01) / math.log(self.task.discount))))
        return max(1, depth)

    def _belief_arrays(self) -> K.BeliefArrays:
        r, tr = self.belief.rewards, self.belief.transitions
        transitions = K.TransitionArrays(tr.counts, tr.known, tr.known_probs, tr.counts.sum(axis=-1))
        if not self._categorical:
            none = np.zeros((1, 1, 1))  # the categorical fields, unread by this kernel
            rewards = K.RewardArrays(r.alpha, r.beta, r.known, r.known_mean, r.scale, none, none,
                                     np.zeros((1, 1)), none, np.zeros((1, 1)))
        else:
            # A pair whose levels are all equal teaches nothing: the kernel treats it as known,
            # always its first level (as a Bernoulli pair of scale 0 always shows 0).
            flat = r.flat
            known = r.known | flat
            first = np.zeros_like(r.known_probs)
            first[..., 0] = 1.0
            known_probs = np.where((flat & ~r.known)[..., None], first, r.known_probs)
            S, A = r.known.shape
            # The kernel reads a known pair's probabilities as its counts with a total of 1.
            counts = np.where(known[..., None], known_probs, r.counts)
            total = np.where(known, 1.0, r.counts.sum(axis=-1))
            rewards = K.RewardArrays(np.ones((S, A)), np.ones((S, A)), known, np.zeros((S, A)), r.scale,
                                     r.levels, counts, total, known_probs, np.zeros((1, 1)))
        rewards = rewards._replace(mean_reward=K.mean_rewards(rewards, self._categorical))
        return K.BeliefArrays(rewards, transitions)

    def _run(self, tree, belief, model, path, settings, work, n, first_sim_id):
        """The one call site of the compiled search."""
        if not self._debug:
            done = self._kernel(tree.arrays, belief, model, path, settings, self._params, work, n, first_sim_id)
        else:
            try:
                done = self._kernel(tree.arrays, belief, model, path, settings, self._params, work, n, first_sim_id)
            except (ValueError, IndexError) as err:  # numba's index checks
                parts = ", ".join(f"{k}={v}" for k, v in self.part_names.items())
                raise ArlkitError(f"search kernel (debug): {err}; parts: {parts}") from None
        if path.fault[0] != K.Fault.NONE:
            raise ArlkitError(self._fault_text(path.fault))
        return done

    def _fault_text(self, fault) -> str:
        """The one line for a part that broke its contract (``fault``: :attr:`K.PathScratch.fault`)."""
        code = int(fault[0])
        v = dict(zip(K.FAULT_FIELDS[code], (int(x) for x in fault[1:])))
        if code == K.Fault.READY:
            visits = v["node_visits"]
            return (f"{self._part_who['expansion']} returned {v['code']} from ready at a node with "
                    f"{visits} visit{'s' if visits != 1 else ''} at depth {v['depth']}; ready must return ROLLOUT (0), "
                    "EXPAND_WITHOUT_QUERIES (1) or EXPAND (2)")
        if code == K.Fault.SELECT:
            n = v["num_actions_s"]
            opened = "query and non-query edges" if v["i_hi"] - v["i_lo"] == 2 else (
                "only query edges (regular RL)" if v["i_lo"] == 1 else "only non-query edges")
            return (f"{self._part_who['selection']} returned edge (i={v['i']}, a={v['a']}) at a node (state "
                    f"{v['state']}) with {n} action{'s' if n != 1 else ''} and {opened} open; select must return "
                    f"{v['i_lo']} <= i < {v['i_hi']} (i_lo <= i < i_hi) and 0 <= a < {n} (num_actions_s)")
        if code == K.Fault.CHOOSE:
            n = v["num_actions_s"]
            return (f"{self._part_who['rollout']} returned action {v['a']} from choose in state {v['state']}, "
                    f"which has {n} action{'s' if n != 1 else ''}; choose must return 0 <= a < {n} (num_actions_s)")
        A = self.task.max_actions
        who = f"{self._part_who['backup']} broke what debug=true checks"
        if code == K.Fault.NODE_VISITS:
            return (f"{who}: node {v['node']} at depth {v['depth']} had {v['before']} visits before a simulation "
                    f"through it and {v['after']} after its backup, not {v['before'] + 1}; a backup must count "
                    "one visit of every node and edge on the path (node_visits, edge_visits)")
        if code == K.Fault.EDGE_VISITS:
            i, a = divmod(v["edge"], A)
            return (f"{who}: edge (i={i}, a={a}) of node {v['node']} at depth {v['depth']} had {v['before']} visits "
                    f"before a simulation through it and {v['after']} after its backup, not {v['before'] + 1}; a "
                    "backup must count one visit of every node and edge on the path (node_visits, edge_visits)")
        where = f"node {v['node']}'s node_value" if v["edge"] < 0 else (
            "edge (i={}, a={})'s edge_q at node {}".format(*divmod(v["edge"], A), v["node"]))
        return f"{who}: {where} at depth {v['depth']} is not finite after its backup; values must stay finite"

    def act(self, t: int, state: int) -> Decision:
        return self._search(t, state, evidence=False)[0]

    def action_info(self, t: int, state: int):
        return self._search(t, state, evidence=True)

    def _search(self, t: int, state: int, evidence: bool):
        """The decision, and its evidence dict when ``evidence`` (else ``None``)."""
        cfg = self.config
        task = self.task
        S, A = task.num_states, task.max_actions
        K.seed_rng(int(self.rng.integers(0, 2**31 - 1)))
        reused = self._reused
        self._reused = None
        if reused is not None and int(reused.arrays.node_state[0]) == state:
            tree = reused
        else:
            tree = SearchTree(A, capacity=self._capacity, max_nodes=cfg.max_nodes)
            K.new_root(tree.arrays, state)
        reused_nodes = tree.num_nodes - 1 if tree is reused else 0
        levels = (S, A, task.num_reward_levels) if self._categorical else (1, 1, 1)
        model = K.ModelScratch(np.zeros((S, A)), np.zeros((S, A)), np.zeros((S, A), dtype=np.int64),
                               np.zeros((S, A, S)), np.zeros((S, A), dtype=np.int64), np.zeros((S, A)),
                               np.zeros(levels))
        max_depth = self._max_depth(t)
        path = K.new_path_scratch(max_depth)
        settings = K.SearchSettings(int(t), int(task.horizon), int(max_depth), float(task.discount), self._cost,
                                    bool(task.regular_rl), int(task.start_state), int(task.steps_per_episode),
                                    self._num_actions, bool(self.rollout.learn_unobserved))
        work = K.PartWork(self.ws, self.q_m, np.zeros((max_depth + 1, 4)))
        belief = self._belief_arrays()
        ro = self.rollout
        ro.prepare(self.ws, self.q_m, self._params.rollout)
        report_every = min([ob.chunk_sims for ob in self.observers if ob.chunk_sims > 0] or [cfg.sims])
        started = time.perf_counter()
        done = 0
        transitions = 0
        chunks = 0
        stopped_early = False
        next_report = report_every
        if not self._chunk_timed:
            self._chunk = max(1, min(self._chunk, FIRST_CHUNK_TRANSITIONS // max_depth))
        while done < cfg.sims:
            want = min(cfg.sims, next_report) - done
            want = min(want, self._chunk, self.max_chunk)
            t0 = time.perf_counter()
            n, steps = self._run(tree, belief, model, path, settings, work, want, done + 1)
            elapsed = time.perf_counter() - t0
            chunks += 1
            done += n
            transitions += steps
            if n == want:
                # Aim the next call at CHUNK_SECONDS: shrink on any timed call, grow (at most 8x
                # on one measurement) only from a full-size one. The chunking never changes
                # the tree: the simulations draw from the kernel's RNG in order.
                # (No floor above one simulation: where one takes long, a deep one, 16 took seconds.)
                target = n * CHUNK_SECONDS / elapsed if elapsed >= 1e-3 else 8.0 * n
                if n == self._chunk or target < self._chunk:
                    self._chunk = int(min(max(1.0, target), 8 * self._chunk, MAX_SIMS))
                    self._chunk_timed = True
            if n < want and not tree.grow():
                stopped_early = True
                break
            if self.observers and done >= next_report and done < cfg.sims:
                root = {"root_q": tree.root_q(), "root_visits": tree.root_visits(), "root_q_se": tree.root_q_se(),
                        "sims": done}
                self.observers.call("on_search_chunk", t, done, tree, root)
                next_report += report_every
        elapsed = time.perf_counter() - started
        self._capacity = max(self._capacity, tree.capacity)
        root_q = tree.root_q()
        root_visits = tree.root_visits()
        root_se = tree.root_q_se()
        decision = self._choose(state, root_q, root_visits, root_se)
        self.stopped_early = stopped_early
        info = None
        if evidence:
            info = {"root_q": root_q, "root_q_se": root_se, "root_visits": root_visits, "sims": done,
                    "transitions": transitions, "num_nodes": tree.num_nodes, "tree": tree, "search_s": elapsed,
                    "stopped_early": stopped_early, "q_m": self.q_m.copy(), "reward_means": self.belief.rewards.mean(),
                    "reward_sd": self.belief.rewards.sd(), "max_depth": max_depth, "reused_nodes": reused_nodes,
                    "chunks": chunks}
        if cfg.reuse:
            self._last = tree
        if self.observers:
            root = {"root_q": root_q, "root_visits": root_visits, "root_q_se": root_se, "sims": done}
            self.observers.call("on_search_chunk", t, done, tree, root)
        return decision, info

    def _choose(self, state, root_q, root_visits, root_se) -> Decision:
        nA = int(self.task.num_actions[state])
        i_lo = 1 if self.task.regular_rl else 0
        rule = self.config.decision
        z = self.config.lcb_z
        best = None
        for i in range(i_lo, 2):
            for a in range(nA):
                n = root_visits[i, a]
                if n == 0:
                    continue
                q = root_q[i, a]
                if rule == "max-q":
                    key = (q, n)
                elif rule == "max-visits":
                    key = (n, q)
                else:  # lcb: an edge without a spread yet (one visit) ranks below every other
                    se = root_se[i, a]
                    key = (q - z * se if np.isfinite(se) else -np.inf, q, n)
                if best is None or key > best[0]:
                    best = (key, i, a)
        if best is None:  # no simulation reached an edge (sims too few for the expansion rule)
            return Decision(False, int(self.rng.integers(nA)))
        _, i, a = best
        return Decision(bool(i) and not self.task.regular_rl, int(a))

    def observe(self, t, state, decision, observed_reward, next_state, episode_end):
        if self._last is not None:
            self._reused = self._subtree_after(state, decision, observed_reward, next_state)
            self._last = None
        self.belief.update(state, decision.action, observed_reward, next_state, episode_end)
        learned = observed_reward
        if learned is None and self.rollout.learn_unobserved:
            # the posterior-mean reward, as the search's simulated agent learns from it
            learned = float(self.belief.rewards.mean()[state, decision.action])
        if learned is not None:
            q = self.q_m
            target = learned
            if not episode_end:
                target += self.config.q_discount * q[next_state, : self.task.num_actions[next_state]].max()
            q[state, decision.action] += self.config.q_lr * (target - q[state, decision.action])

    def _subtree_after(self, state, decision, observed_reward, next_state):
        """The last tree's subtree below the real outcome, as a new tree (None if the search
        never simulated that outcome)."""
        tree = self._last
        i = 1 if (decision.query or self.task.regular_rl) else 0
        if i == 0:
            bit = -1
        elif self._categorical:  # the level index, as the kernel keys the child
            r = self.belief.rewards
            s, a = state, decision.action
            bit = 0 if r.flat[s, a] else r.level_index(s, a, observed_reward)
        else:
            bit = 1 if (observed_reward or 0.0) > 0 else 0
        for child in tree.children(0, i, decision.action):
            ar = tree.arrays
            if int(ar.node_state[child]) == next_state and int(ar.node_reward[child]) == bit:
                out = SearchTree(tree.num_actions, capacity=tree.capacity, max_nodes=self.config.max_nodes)
                K.extract_subtree(tree.arrays, child, out.arrays)
                return out
        return None

    def summary(self):
        return {}
