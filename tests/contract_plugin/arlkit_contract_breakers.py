"""Planner parts and an observer that each break arlkit's plugin contract in one way.

Every part is otherwise an ordinary, compiled, correctly typed part: the composition-time
type checks pass, and only what the kernels *return* or *do* is wrong. The breakers of the
four slots each have a twin that keeps the contract (``*-kept``), the same kernel function
with its fault switched off, so that a test breaks one slot and keeps the other three. One rollout keeps the
contract on purpose (``kernel-rng``): it draws from the kernel RNG, for the RNG contract's test. Used by
tests/test_plugin_contract.py through an installed distribution.
"""

import attrs
import numpy as np

from arlkit import Observer, component, hookimpl, param
from arlkit.search.parts import (ROLLOUT, BackupKernels, ExpansionKernels, RolloutKernels, SelectionKernels,
                                 immediate_ready, kernel_jit, mean_backup, noop_begin, noop_learn, noop_prepare,
                                 ucb_select, uniform_choose)


# --- the parts that break a contract, and their contract-keeping twins ------------------------
# Each slot has one kernel function whose last parameter picks its fault (0: none). A breaker
# and its twin return the same function, so every combination of them composes one search
# kernel per build: the tests compile two (debug off and on) instead of one per breaker and
# build. Only the params differ, and the error messages name the component chosen.
FAULT_NONE = 0.0


@kernel_jit
def select_or_seven(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params):
    """UCB (params[0] = u, params[1] = 0: not scaled by depth), or, when params[2] is 1,
    action 7 whatever the node has (it segfaulted the search before the checks)."""
    if params[2] == 1.0:
        return i_lo, 7
    return ucb_select(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params)


@component("selection", "ucb-kept")
@attrs.frozen
class UcbKept:
    """UCB with u = 1: keeps the contract."""

    def kernels(self, planner, task):
        return SelectionKernels(select_or_seven, np.array([1.0, 0.0, FAULT_NONE]))


@component("selection", "edge-seven")
@attrs.frozen
class EdgeSeven:
    """Always follows action 7, whatever the node has."""

    def kernels(self, planner, task):
        return SelectionKernels(select_or_seven, np.array([1.0, 0.0, 1.0]))


@kernel_jit
def ready_or_seven(node_visits, depth, remaining, num_children, params):
    """BAMCP's expansion (from the second visit on), or, when params[0] is 1, 7 (no such code) there."""
    ready = immediate_ready(node_visits, depth, remaining, num_children, params)
    return 7 if params[0] == 1.0 and ready != ROLLOUT else ready


@component("expansion", "immediate-kept")
@attrs.frozen
class ImmediateKept:
    """BAMCP's expansion: keeps the contract."""

    def kernels(self, planner, task):
        return ExpansionKernels(ready_or_seven, np.array([FAULT_NONE]))


@component("expansion", "ready-seven")
@attrs.frozen
class ReadySeven:
    """Rolls out from a new leaf, then answers 7 (no such code)."""

    def kernels(self, planner, task):
        return ExpansionKernels(ready_or_seven, np.array([1.0]))


@kernel_jit
def choose_or_past_the_end(ws, params, s, num_actions_s):
    """A uniformly random action, or, when params[0] is 1, the action one past the state's last."""
    if params[0] == 1.0:
        return num_actions_s
    return uniform_choose(ws, params, s, num_actions_s)


@component("rollout", "random-kept")
@attrs.frozen
class RandomKept:
    """Uniformly random rollout actions: keeps the contract."""

    def kernels(self, planner, task):
        return RolloutKernels(noop_prepare, noop_begin, choose_or_past_the_end, noop_learn, np.array([FAULT_NONE]), 1)


@component("rollout", "past-the-end")
@attrs.frozen
class PastTheEnd:
    """Rolls out with the action one past the state's last."""

    def kernels(self, planner, task):
        return RolloutKernels(noop_prepare, noop_begin, choose_or_past_the_end, noop_learn, np.array([1.0]), 1)


@kernel_jit
def backup_or_break(tree, path, depth, leaf_return, discount, params):
    """The mean backup; when params[0] is 1, the last return written into every value on the
    path and no visit counted (the selection rules read them); when it is 2, the mean backup
    and then a nan in the leaf's value from the third simulation on."""
    if params[0] == 1.0:
        g = leaf_return
        A = tree.edge_visits.shape[2]
        for d in range(depth - 1, -1, -1):
            g = path.net[d] + discount * g
            node = path.node[d]
            e = path.edge[d]
            tree.edge_q[node, e // A, e % A] = g
            tree.node_value[node] = g
        return
    mean_backup(tree, path, depth, leaf_return, discount, params)
    if params[0] == 2.0 and tree.node_visits[0] >= 3:
        tree.node_value[path.node[depth]] = np.nan


@component("backup", "mean-kept")
@attrs.frozen
class MeanKept:
    """The mean backup: keeps the contract."""

    def kernels(self, planner, task):
        return BackupKernels(backup_or_break, np.array([FAULT_NONE]))


@component("backup", "no-counts")
@attrs.frozen
class NoCounts:
    """Writes the last return into every value on the path and counts no visit."""

    def kernels(self, planner, task):
        return BackupKernels(backup_or_break, np.array([1.0]))


@component("backup", "nan-after-three")
@attrs.frozen
class NanAfterThree:
    """The mean backup, then a nan in the leaf's value from the third simulation on."""

    def kernels(self, planner, task):
        return BackupKernels(backup_or_break, np.array([2.0]))


# --- a rollout whose kernels() returns another kind's tuple -------------------------------------
@kernel_jit
def select_first(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params):
    return i_lo, 0


@component("rollout", "wrong-tuple")
@attrs.frozen
class WrongTuple:
    """Returns a SelectionKernels from a rollout's kernels()."""

    def kernels(self, planner, task):
        return SelectionKernels(select_first, np.zeros(1))


# --- a selection whose key names are also other parts' (temperature: q-learner; k: delayed) -----
@kernel_jit
def select_least_tried(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params):
    """The least visited open edge, ties to the highest Q plus params[0] (a 'temperature')."""
    best_i, best_a, best_n, best_q = i_lo, 0, -1, 0.0
    for i in range(i_lo, i_hi):
        for a in range(num_actions_s):
            n = tree.edge_visits[node, i, a]
            q = tree.edge_q[node, i, a] + params[0]
            if best_n < 0 or n < best_n or (n == best_n and q > best_q):
                best_i, best_a, best_n, best_q = i, a, n, q
    return best_i, best_a


@component("selection", "hot-least-tried")
@attrs.frozen
class HotLeastTried:
    """The least visited edge; its keys reuse names other parts have."""

    temperature: float = param(1.0, "added to every Q before ties are broken", ge=0.0)
    k: int = param(1, "unused: a key name the delayed expansion has too", ge=1)

    def kernels(self, planner, task):
        return SelectionKernels(select_least_tried, np.array([self.temperature, float(self.k)]))


# --- a rollout that keeps the RNG contract: it draws from np.random, the kernel RNG ---------
@kernel_jit
def choose_by_kernel_rng(ws, params, s, num_actions_s):
    return int(np.random.random() * num_actions_s)


@component("rollout", "kernel-rng")
@attrs.frozen
class KernelRng:
    """Uniformly random rollout actions drawn from the kernel RNG (np.random)."""

    def kernels(self, planner, task):
        return RolloutKernels(noop_prepare, noop_begin, choose_by_kernel_rng, noop_learn, np.zeros(1), 1)


# --- an observer that raises in on_step --------------------------------------------------------
class FailingObserver(Observer):
    def __init__(self, at):
        self.at = at

    def on_step(self, record, agent):
        if record.t >= self.at:
            raise RuntimeError(f"cannot record step {record.t}")


@component("observer", "fails-on-step")
@attrs.frozen
class FailsOnStep:
    """Raises in on_step from step `at` on."""

    at: int = param(2, "the first step it fails at", ge=0)

    def build(self):
        return FailingObserver(self.at)


class StepLog(Observer):
    """Appends one line per real step to a file, and 'end' when the run ends."""

    def __init__(self, path):
        self.path = path

    def on_run_start(self, info):
        with open(self.path, "w", encoding="utf-8") as fh:
            fh.write("start\n")

    def on_step(self, record, agent):
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(f"step {record.t}\n")

    def on_run_end(self, result):
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(f"end {result.steps}\n")


@component("observer", "step-log")
@attrs.frozen
class StepLogConfig:
    """Writes one line per step to `path`."""

    path: str = param("steps.log", "the file it writes")

    def build(self):
        return StepLog(self.path)


@hookimpl
def register_selections(register):
    register(UcbKept)
    register(EdgeSeven)
    register(HotLeastTried)


@hookimpl
def register_expansions(register):
    register(ImmediateKept)
    register(ReadySeven)


@hookimpl
def register_rollouts(register):
    register(RandomKept)
    register(PastTheEnd)
    register(WrongTuple)
    register(KernelRng)


@hookimpl
def register_backups(register):
    register(MeanKept)
    register(NoCounts)
    register(NanAfterThree)


@hookimpl
def register_observers(register):
    register(FailsOnStep)
    register(StepLogConfig)
