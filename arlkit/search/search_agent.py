"""The composed planner as an agent: each real step's search, run by the composed kernel in
chunks of bounded wall time (Ctrl-C is seen, and observers run, between chunks) on one tree
or, with ``threads=N``, on N trees at once (:mod:`arlkit.search.lanes`), then the decision
(:mod:`arlkit.search.decision`), its evidence when asked, and the real step's learning.
:class:`arlkit.search.planner.SearchPlannerConfig` builds it."""

from __future__ import annotations

import math
import os
import time
import weakref
from concurrent.futures import ThreadPoolExecutor, wait

import numba
import numpy as np

from arlkit.agents.base import Agent, Decision
from arlkit.belief import CategoricalRewardBelief
from arlkit.errors import ArlkitError
from arlkit.observers import ObserverSet
from arlkit.search import kernel as K
from arlkit.search.composed import compile_lock, composed_kernel
from arlkit.search.decision import best_edge_of
from arlkit.search.lanes import Lane, available_cores, share, shutdown_executors, tree_seed
from arlkit.search.slots import PartKernels
from arlkit.search.tree import SearchTree, merged_root

__all__ = ["SearchPlanner", "CHUNK_SECONDS", "FIRST_CHUNK_TRANSITIONS", "MAX_SIMS", "debug_enabled"]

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

    def __init__(self, config, task, seed, belief, kernels: PartKernels, part_names: dict):
        """``kernels``: the parts' kernels (:func:`arlkit.search.slots.part_kernels`);
        ``part_names``: each part slot's ``(component name, plugin name)``."""
        self.config = config
        self.task = task
        self.belief = belief
        self.kernels = kernels
        self.part_names = {slot: f"{name} (plugin {plugin})" for slot, (name, plugin) in part_names.items()}
        self._part_who = {slot: f"{slot} {name!r} (plugin {plugin!r})" for slot, (name, plugin) in part_names.items()}
        self.rng = np.random.default_rng(seed)
        S, A = task.num_states, task.max_actions
        self.q_m = np.full((S, A), float(config.q_init))
        self.ws = np.zeros((max(1, kernels.planes), S, A))
        self.observers = ObserverSet()
        self._capacity = config.capacity
        self._num_actions = task.num_actions.astype(np.int64)
        self._cost = float(task.query_cost)  # the task view already says 0 for regular RL
        self._debug = debug_enabled(config)
        self._categorical = isinstance(belief.rewards, CategoricalRewardBelief)
        self._kernel = composed_kernel(kernels, debug=self._debug, categorical=self._categorical)
        self._params = K.PartParams(*kernels.params)
        self._chunk = 256  # simulations per compiled call, adapted to take about CHUNK_SECONDS
        self._chunk_timed = False  # whether _chunk comes from a timed call (else it is bounded by transitions)
        self.max_chunk = MAX_SIMS  # an upper bound on it (tests set it to show chunking changes nothing)
        self._last = None  # the last search's trees, kept only with reuse
        self._reused = None  # the subtrees the next search starts from (one per tree, or None)
        self.threads = available_cores() if config.threads is None else int(config.threads)
        # With the JIT disabled the kernels draw from NumPy's one global generator: the trees
        # then take turns in this thread, each with its generator state kept between turns.
        self._serial = bool(numba.config.DISABLE_JIT)
        self._executors: list[ThreadPoolExecutor] = []  # tree k >= 1 runs on self._executors[k - 1]
        self._finalizer = None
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
            rewards = K.BetaRewardArrays(r.alpha, r.beta, r.known, r.known_mean, r.scale, None)
        else:
            # A pair whose levels are all equal teaches nothing: the kernel treats it as known,
            # always its first level (as a Bernoulli pair of scale 0 always shows 0).
            flat = r.flat
            known = r.known | flat
            first = np.zeros_like(r.known_probs)
            first[..., 0] = 1.0
            known_probs = np.where((flat & ~r.known)[..., None], first, r.known_probs)
            # The kernel reads a known pair's probabilities as its counts with a total of 1.
            counts = np.where(known[..., None], known_probs, r.counts)
            total = np.where(known, 1.0, r.counts.sum(axis=-1))
            rewards = K.CategoricalRewardArrays(r.levels, counts, total, known, None)
        rewards = rewards._replace(mean_reward=K.mean_rewards(rewards))
        return K.BeliefArrays(rewards, transitions)

    def _run(self, tree, belief, model, path, settings, work, n, first_sim_id):
        """The one call site of the compiled search."""
        with compile_lock(self._kernel):  # the first call only: one process compiles, the others load
            if not self._debug:
                done = self._kernel(tree.arrays, belief, model, path, settings, self._params, work, n, first_sim_id)
            else:
                try:
                    done = self._kernel(tree.arrays, belief, model, path, settings, self._params, work, n,
                                        first_sim_id)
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

    def _new_lane(self, k, n_trees, state, reused, max_depth, view) -> Lane:
        """Tree ``k`` of ``n_trees``: the reused subtree if it starts in ``state``, else a fresh
        root; its own scratch arrays (the rollout workspace copied from tree 0's, prepared);
        ``view`` the search's :class:`~arlkit.search.kernel.BeliefView`."""
        cfg, task = self.config, self.task
        S, A = task.num_states, task.max_actions
        reused_nodes = 0
        if reused is not None and int(reused.arrays.node_state[0]) == state:
            tree = reused
            reused_nodes = tree.num_nodes - 1
        else:
            # max_nodes bounds the memory of the whole search: each of N trees gets 1/N of it
            max_nodes = cfg.max_nodes if n_trees == 1 else max(2, cfg.max_nodes // n_trees)
            tree = SearchTree(A, capacity=self._capacity, max_nodes=max_nodes)
            K.new_root(tree.arrays, state)
        model = K.new_model_scratch(S, A, task.num_reward_levels if self._categorical else 0)
        path = K.new_path_scratch(max_depth)
        work = K.PartWork(self.ws if k == 0 else self.ws.copy(), self.q_m, np.zeros((max_depth + 1, 4)), view)
        return Lane(tree, model, path, work, share(cfg.sims, n_trees, k), reused_nodes)

    def _lane_thread(self, k):
        """The single thread that runs every call of tree ``k >= 1`` (tree 0 runs in the
        caller's): numba's generator is per thread, so a tree's stream is that thread's."""
        while len(self._executors) < k:
            self._executors.append(ThreadPoolExecutor(max_workers=1,
                                                      thread_name_prefix=f"arlkit-tree{len(self._executors) + 1}"))
        if self._finalizer is None:
            self._finalizer = weakref.finalize(self, shutdown_executors, self._executors)
        return self._executors[k - 1]

    def _seed_lanes(self, lanes, step_seed):
        """Seed each tree's stream (tree 0's was seeded first, in this thread, as it always was)."""
        if len(lanes) == 1:
            return
        if self._serial:  # the JIT disabled: one NumPy generator, its state kept per tree
            lanes[0].rng_state = np.random.get_state()
            for k in range(1, len(lanes)):
                np.random.seed(tree_seed(step_seed, k))
                lanes[k].rng_state = np.random.get_state()
            return
        for k in range(1, len(lanes)):
            self._lane_thread(k).submit(K.seed_rng, tree_seed(step_seed, k))

    def _advance(self, lane: Lane, want, belief, settings):
        """One compiled call of ``want`` simulations on ``lane``'s tree; grow it if it filled."""
        c0 = time.thread_time()
        n, steps = self._run(lane.tree, belief, lane.model, lane.path, settings, lane.work, want, lane.done + 1)
        lane.last_cpu = time.thread_time() - c0
        lane.cpu += lane.last_cpu
        lane.calls += 1
        lane.done += n
        lane.transitions += steps
        lane.last = n
        if n < want and not lane.tree.grow():
            lane.stopped = True

    def _advance_all(self, lanes, wants: dict, belief, settings):
        """One round: ``wants[k]`` simulations on each tree ``k`` in it, at the same time."""
        if len(lanes) == 1:
            self._advance(lanes[0], wants[0], belief, settings)
            return
        if self._serial:
            for k, want in wants.items():
                np.random.set_state(lanes[k].rng_state)
                self._advance(lanes[k], want, belief, settings)
                lanes[k].rng_state = np.random.get_state()
            return
        futures = [self._lane_thread(k).submit(self._advance, lanes[k], want, belief, settings)
                   for k, want in wants.items() if k > 0]
        try:
            if 0 in wants:
                self._advance(lanes[0], wants[0], belief, settings)
        finally:
            wait(futures)  # no tree is left running when this returns or raises
        for f in futures:
            f.result()

    def action_info(self, t: int, state: int):
        return self._search(t, state, evidence=True)

    def _search(self, t: int, state: int, evidence: bool):
        """Search from ``state`` at real step ``t`` and decide: the decision, and its evidence
        dict when ``evidence`` (else ``None``; :meth:`act` asks for none).

        With ``threads=N`` (N > 1; at most ``sims``) the search is root-parallel: N trees from
        the same root belief, tree ``k`` with ``sims // N`` simulations (one more for the first
        ``sims % N``) and its own random stream (:func:`tree_seed`), searched at the same time,
        each on its own thread (the compiled kernel releases the GIL). They run in rounds of
        one compiled call each (about ``CHUNK_SECONDS``), so that Ctrl-C and the observers are
        served between rounds as between the chunks of one tree. The decision, ``root_q``,
        ``root_visits`` and ``root_q_se`` (in ``info`` and for the observers) are those of the
        merged root (:func:`arlkit.search.tree.merged_root`); ``sims``, ``transitions``,
        ``num_nodes``, ``reused_nodes`` and ``chunks`` are summed over the trees;
        ``stopped_early`` is true if any tree filled its share of ``max_nodes`` (each gets
        ``max_nodes // N``). ``search_cpu_s`` is the CPU time of the compiled calls (every
        thread's), ``critical_cpu_s`` the sum over rounds of the slowest tree's: the search's
        wall time on a machine with a free core per thread, less the threads' hand-offs. ``info["tree"]`` (and the tree an observer gets) is tree 0, a
        search of ``sims / N`` simulations; ``info["trees"]`` holds them all. With ``reuse``,
        each tree continues from its own subtree below the real outcome. ``threads=1`` is the
        one-tree search, number for number.
        """
        cfg = self.config
        task = self.task
        step_seed = int(self.rng.integers(0, 2**31 - 1))
        K.seed_rng(tree_seed(step_seed, 0))
        n_trees = min(self.threads, cfg.sims)
        reused = self._reused or []
        self._reused = None
        max_depth = self._max_depth(t)
        belief = self._belief_arrays()
        view = K.belief_view(belief, self._cost)
        lanes = [self._new_lane(k, n_trees, state, reused[k] if k < len(reused) else None, max_depth, view)
                 for k in range(n_trees)]
        settings = K.SearchSettings(int(t), int(task.horizon), int(max_depth), float(task.discount), self._cost,
                                    bool(task.regular_rl), int(task.start_state), int(task.steps_per_episode),
                                    self._num_actions, bool(self.kernels.learn_unobserved))
        self.kernels.prepare(self.ws, self.q_m, self._params.rollout)
        for lane in lanes[1:]:
            lane.work.rollout[...] = self.ws
        self._seed_lanes(lanes, step_seed)
        report_every = min([ob.chunk_sims for ob in self.observers if ob.chunk_sims > 0] or [cfg.sims])
        started = time.perf_counter()
        next_report = report_every
        if not self._chunk_timed:
            self._chunk = max(1, min(self._chunk, FIRST_CHUNK_TRANSITIONS // max_depth))
        critical_cpu = 0.0
        while True:
            active = [k for k, lane in enumerate(lanes) if not lane.stopped and lane.done < lane.quota]
            if not active:
                break
            goal = min(cfg.sims, next_report)
            wants = {k: min(share(goal, n_trees, k) - lanes[k].done, self._chunk, self.max_chunk) for k in active}
            wants = {k: w for k, w in wants.items() if w > 0}
            if not wants:  # every tree has its share of the observers' next report point
                if self.observers:
                    done = sum(lane.done for lane in lanes)
                    root = dict(merged_root([lane.tree for lane in lanes]), sims=done)
                    self.observers.call("on_search_chunk", t, done, lanes[0].tree, root)
                next_report += report_every
                continue
            t0 = time.perf_counter()
            self._advance_all(lanes, wants, belief, settings)
            elapsed = time.perf_counter() - t0
            critical_cpu += max(lanes[k].last_cpu for k in wants)
            if all(lanes[k].last == w for k, w in wants.items()):
                # Aim the next call at CHUNK_SECONDS: shrink on any timed call, grow (at most 8x
                # on one measurement) only from a full-size one. The chunking never changes
                # the tree: the simulations draw from the tree's RNG in order.
                # (No floor above one simulation: where one takes long, a deep one, 16 took seconds.)
                n = max(wants.values())
                target = n * CHUNK_SECONDS / elapsed if elapsed >= 1e-3 else 8.0 * n
                if n == self._chunk or target < self._chunk:
                    self._chunk = int(min(max(1.0, target), 8 * self._chunk, MAX_SIMS))
                    self._chunk_timed = True
        elapsed = time.perf_counter() - started
        trees = [lane.tree for lane in lanes]
        self._capacity = max([self._capacity] + [tree.capacity for tree in trees])
        root = merged_root(trees)
        root_q, root_visits, root_se = root["root_q"], root["root_visits"], root["root_q_se"]
        decision = self._choose(state, root_q, root_visits, root_se)
        done = sum(lane.done for lane in lanes)
        self.stopped_early = any(lane.stopped for lane in lanes)
        info = None
        if evidence:
            info = {"root_q": root_q, "root_q_se": root_se, "root_visits": root_visits, "sims": done,
                    "transitions": sum(lane.transitions for lane in lanes),
                    "num_nodes": sum(tree.num_nodes for tree in trees), "tree": trees[0], "search_s": elapsed,
                    "stopped_early": self.stopped_early, "q_m": self.q_m.copy(),
                    "reward_means": self.belief.rewards.mean(), "reward_sd": self.belief.rewards.sd(),
                    "max_depth": max_depth, "reused_nodes": sum(lane.reused_nodes for lane in lanes),
                    "chunks": sum(lane.calls for lane in lanes), "threads": n_trees, "trees": trees,
                    "search_cpu_s": sum(lane.cpu for lane in lanes), "critical_cpu_s": critical_cpu}
        if cfg.reuse:
            self._last = trees
        if self.observers:
            self.observers.call("on_search_chunk", t, done, trees[0], dict(root, sims=done))
        return decision, info

    def _choose(self, state, root_q, root_visits, root_se) -> Decision:
        nA = int(self.task.num_actions[state])
        best = best_edge_of(root_q, root_visits, root_se, rule=self.config.decision, lcb_z=self.config.lcb_z,
                            regular_rl=bool(self.task.regular_rl), num_actions=nA)
        if best is None:  # no simulation reached an edge (sims too few for the expansion rule)
            return Decision(False, int(self.rng.integers(nA)))
        i, a = best
        return Decision(bool(i) and not self.task.regular_rl, int(a))

    def observe(self, t, state, decision, observed_reward, next_state, episode_end):
        if self._last is not None:
            self._reused = [self._subtree_after(tree, state, decision, observed_reward, next_state)
                            for tree in self._last]
            self._last = None
        self.belief.update(state, decision.action, observed_reward, next_state, episode_end)
        learned = observed_reward
        if learned is None and self.kernels.learn_unobserved:
            # the posterior-mean reward, as the search's simulated agent learns from it
            learned = float(self.belief.rewards.mean()[state, decision.action])
        if learned is not None:
            q = self.q_m
            target = learned
            if not episode_end:
                target += self.config.q_discount * q[next_state, : self.task.num_actions[next_state]].max()
            q[state, decision.action] += self.config.q_lr * (target - q[state, decision.action])

    def _subtree_after(self, tree, state, decision, observed_reward, next_state):
        """``tree``'s subtree below the real outcome, as a new tree (None if that search
        never simulated that outcome)."""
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
                out = SearchTree(tree.num_actions, capacity=tree.capacity, max_nodes=tree.max_nodes)
                K.extract_subtree(tree.arrays, child, out.arrays)
                return out
        return None

    def summary(self):
        return {}
