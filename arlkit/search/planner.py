"""The search planner agent: BAMCP and BAMCP++ are compositions of its parts.

``SearchPlannerConfig.build(task, seed)`` composes the planner once (resolving its belief,
expansion and rollout parts through the registry); each real step then runs the compiled
kernel. Plugins are consulted only at composition time, never per simulation.
"""

from __future__ import annotations

import math
import time

import attrs
import numpy as np

from arlkit.agents.base import BELIEF_SLOTS, Agent, Decision, build_belief
from arlkit.compose import PartSlot, parse_with_parts, resolved_parts
from arlkit.params import param
from arlkit.search import kernel as K
from arlkit.search.composed import composed_kernel
from arlkit.search.tree import SearchTree

__all__ = ["SearchPlannerConfig", "SearchPlanner", "PLANNER_SLOTS"]

PLANNER_SLOTS = (
    PartSlot("expansion", "expansion", "immediate", "tree expansion part: immediate (BAMCP) or delayed (BAMCP++)"),
    PartSlot("rollout", "rollout", "q-learner", "rollout part: q-learner (BAMCP), episodic (BAMCP++) or random"),
) + BELIEF_SLOTS


@attrs.frozen
class SearchPlannerConfig:
    """Monte-Carlo tree search over the Bayes-adaptive ARL problem (BAMCP-style).

    Fields (spec keys), with defaults:
        sims: simulations per real step (10000).
        u: UCB exploration constant (3.0).
        u_scale: ``none`` (the paper: one u everywhere) or ``depth`` (u times the share of
            the search depth left at the node, matching the range of the returns compared).
        depth: maximum search depth in steps; 0 = to the end of the horizon (with a
            discount below 1: until discount^depth < 0.01).
        q_lr: learning rate of the real Q-learner Q_M (0.1).
        q_discount: discount of Q_M and of rollout Q-learning (0.95).
        q_init: initial value of every Q_M entry (0.0).
        max_nodes: bound on tree nodes; at the bound the search stops early (info says so).
        capacity: initial tree capacity in nodes; it doubles when full (4096).
        reuse: start each search from the previous tree's subtree below the real step's
            (query, action, observation) instead of an empty tree (False, as the paper).
    Parts (spec keys ``expansion``, ``rollout``, ``rewards``, ``transitions``) and their
    keys are listed by ``arlkit plugins``.
    """

    part_slots = PLANNER_SLOTS
    sims: int = param(10_000, "simulations per real step", ge=1)
    u: float = param(3.0, "UCB exploration constant", ge=0.0)
    u_scale: str = param("none", "none: the same u at every node (the paper); depth: u times the share of "
                         "the search depth left, so exploration matches the shrinking range of returns",
                         choices=("none", "depth"))
    depth: int = param(0, "maximum search depth (0: to the horizon)", ge=0)
    q_lr: float = param(0.1, "learning rate of the real Q-learner Q_M", gt=0.0, le=1.0)
    q_discount: float = param(0.95, "discount of Q_M and of rollout Q-learning", ge=0.0, le=1.0)
    q_init: float = param(0.0, "initial value of Q_M")
    max_nodes: int = param(5_000_000, "bound on tree nodes (memory); the search stops early there", ge=2)
    capacity: int = param(4096, "initial tree capacity (doubles when full)", ge=2)
    reuse: bool = param(False, "keep the subtree of the real step's outcome as the next search's start")
    parts: dict = attrs.field(factory=dict, repr=False)

    @classmethod
    def from_spec_values(cls, values, registry):
        return parse_with_parts(cls, values, registry, owner=cls.component_name)

    def build(self, task, seed, oracle=None, registry=None):
        from arlkit.registry import get_registry

        registry = registry or get_registry()
        parts = resolved_parts(self)
        expansion = parts["expansion"].config(registry).kernels(self, task)
        rollout = parts["rollout"].config(registry).kernels(self, task)
        belief = build_belief(registry, self, task)
        if not hasattr(belief.rewards, "alpha"):  # the kernel reads Beta-Bernoulli arrays only (for now)
            from arlkit.errors import ConfigError
            raise ConfigError(f"{self.component_name}: the search does not handle categorical reward beliefs yet "
                              f"({task.name} has {task.reward_levels.shape[2]} reward levels per pair); use a "
                              f"model-free agent (first-n, mcch), psrl, or rewards=beta-bernoulli on two-level "
                              f"rewards (0, scale)")
        return SearchPlanner(self, task, seed, belief, expansion, rollout)


class SearchPlanner(Agent):
    """A composed planner. ``action_info`` returns the decision and its evidence:
    ``root_q`` ``[2, A]`` (NaN: untried), ``root_visits`` ``[2, A]``, ``sims``,
    ``transitions``, ``num_nodes``, ``tree`` (this step's :class:`SearchTree`),
    ``search_s``, ``stopped_early``, ``q_m`` ``[S, A]``, ``reward_means`` ``[S, A]``."""

    def __init__(self, config: SearchPlannerConfig, task, seed, belief, expansion, rollout):
        self.config = config
        self.task = task
        self.belief = belief
        self.expansion = expansion
        self.rollout = rollout
        self.rng = np.random.default_rng(seed)
        S, A = task.num_states, task.max_actions
        self.q_m = np.full((S, A), float(config.q_init))
        self.ws = np.zeros((max(1, rollout.planes), S, A))
        self.observers = []
        self._capacity = config.capacity
        self._num_actions = task.num_actions.astype(np.int64)
        self._cost = float(task.query_cost)  # the task view already says 0 for regular RL
        self._kernel = composed_kernel(expansion.ready, rollout.begin, rollout.choose, rollout.learn)
        self._last = None  # the last search's tree, kept only with reuse
        self._reused = None  # the subtree the next search starts from

    def attach_observers(self, observers):
        self.observers = list(observers)

    def _max_depth(self, t: int) -> int:
        remaining = self.task.horizon - t
        depth = remaining
        if self.config.depth > 0:
            depth = min(depth, self.config.depth)
        elif self.task.discount < 1.0:
            depth = min(depth, int(math.ceil(math.log(0.01) / math.log(self.task.discount))))
        return max(1, depth)

    def _belief_tuple(self):
        r, tr = self.belief.rewards, self.belief.transitions
        return (r.alpha, r.beta, r.known, r.known_mean, r.scale, tr.counts, tr.known, tr.known_probs,
                tr.counts.sum(axis=-1))

    def action_info(self, t: int, state: int):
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
        model = (np.zeros((S, A)), np.zeros((S, A)), np.zeros((S, A), dtype=np.int64), np.zeros((S, A, S)),
                 np.zeros((S, A), dtype=np.int64), np.zeros((S, A)))
        max_depth = self._max_depth(t)
        path_node = np.zeros(max_depth + 1, dtype=np.int32)
        path_edge = np.zeros(max_depth + 1, dtype=np.int32)
        path_net = np.zeros(max_depth + 1)
        belief = self._belief_tuple()
        ex, ro = self.expansion, self.rollout
        ro.prepare(self.ws, self.q_m, ro.params)
        chunk = min([ob.chunk_sims for ob in self.observers if ob.chunk_sims > 0] or [cfg.sims])
        started = time.perf_counter()
        done = 0
        transitions = 0
        stopped_early = False
        next_report = chunk
        while done < cfg.sims:
            want = min(cfg.sims, next_report) - done
            n, steps = self._kernel(
                tree.arrays, want, done + 1, t, task.horizon, max_depth, cfg.u, cfg.u_scale == "depth",
                task.discount, self._cost,
                task.regular_rl, self._num_actions, task.start_state, task.steps_per_episode, belief, model,
                path_node, path_edge, path_net, ex.params, ro.params, self.ws, self.q_m)
            done += n
            transitions += steps
            if n < want and not tree.grow():
                stopped_early = True
                break
            if self.observers and done >= next_report and done < cfg.sims:
                root = {"root_q": tree.root_q(), "root_visits": tree.root_visits(), "sims": done}
                for ob in self.observers:
                    ob.on_search_chunk(t, done, tree, root)
                next_report += chunk
        elapsed = time.perf_counter() - started
        self._capacity = max(self._capacity, tree.capacity)
        root_q = tree.root_q()
        root_visits = tree.root_visits()
        decision = self._choose(state, root_q, root_visits)
        info = {"root_q": root_q, "root_visits": root_visits, "sims": done, "transitions": transitions,
                "num_nodes": tree.num_nodes, "tree": tree, "search_s": elapsed, "stopped_early": stopped_early,
                "q_m": self.q_m.copy(), "reward_means": self.belief.rewards.mean(), "max_depth": max_depth,
                "reused_nodes": reused_nodes}
        if cfg.reuse:
            self._last = tree
        if self.observers:
            root = {"root_q": root_q, "root_visits": root_visits, "sims": done}
            for ob in self.observers:
                ob.on_search_chunk(t, done, tree, root)
        return decision, info

    def _choose(self, state, root_q, root_visits) -> Decision:
        nA = int(self.task.num_actions[state])
        i_lo = 1 if self.task.regular_rl else 0
        best = None
        for i in range(i_lo, 2):
            for a in range(nA):
                if root_visits[i, a] == 0:
                    continue
                key = (root_q[i, a], root_visits[i, a])
                if best is None or key > best[0]:
                    best = (key, i, a)
        if best is None:  # no simulation reached an edge (sims too few for the expansion rule)
            return Decision(False, int(self.rng.integers(nA)))
        _, i, a = best
        return Decision(bool(i) and not self.task.regular_rl, int(a))

    def observe(self, t, state, decision, observed_reward, next_state, episode_end):
        if self._last is not None:
            self._reused = self._subtree_after(decision, observed_reward, next_state)
            self._last = None
        self.belief.update(state, decision.action, observed_reward, next_state, episode_end)
        if observed_reward is not None:
            q = self.q_m
            target = observed_reward
            if not episode_end:
                target += self.config.q_discount * q[next_state, : self.task.num_actions[next_state]].max()
            q[state, decision.action] += self.config.q_lr * (target - q[state, decision.action])

    def _subtree_after(self, decision, observed_reward, next_state):
        """The last tree's subtree below the real outcome, as a new tree (None if the search
        never simulated that outcome)."""
        tree = self._last
        i = 1 if (decision.query or self.task.regular_rl) else 0
        bit = -1 if i == 0 else (1 if (observed_reward or 0.0) > 0 else 0)
        for child in tree.children(0, i, decision.action):
            ar = tree.arrays
            if int(ar.node_state[child]) == next_state and int(ar.node_reward[child]) == bit:
                out = SearchTree(tree.num_actions, capacity=tree.capacity, max_nodes=self.config.max_nodes)
                K.extract_subtree(tree.arrays, child, out.arrays)
                return out
        return None

    def summary(self):
        return {}


