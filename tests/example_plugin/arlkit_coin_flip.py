"""An example third-party arlkit plugin.

It implements every hook in :mod:`arlkit.hookspecs` once, so that a test can check that each
kind of component registers: a ``coin-flip`` environment, a ``fair-coin`` belief, an
``always-query-random`` agent, a tree-expansion part, a selection rule, a backup rule and a
rollout part (numba kernels the planner calls), two query heuristics, an observer, an
experiment-report recorder and a subcommand (``arlkit coin-toss``).
"""

import attrs
import numpy as np

from arlkit import Agent, ARLProblem, Decision, Observer, RewardBelief, component, hookimpl, param
from arlkit.modelfree.heuristics import QueryHeuristic
from arlkit.search.parts import (EXPAND, ROLLOUT, BackupKernels, ExpansionKernels, RolloutKernels,
                                 SelectionKernels, kernel_jit, mean_backup, noop_begin, noop_learn, noop_prepare)


# --- an environment -----------------------------------------------------------------------------
@component("environment", "coin-flip")
@attrs.frozen
class CoinFlip:
    """A biased coin: one state, one action, one step per episode; heads pays 1."""

    p: float = param(0.5, "probability of heads", ge=0.0, le=1.0)
    flips: int = param(10, "number of flips (episodes)", ge=1)

    def build(self) -> ARLProblem:
        return ARLProblem(num_actions=[1], transitions=[[[1.0]]], reward_means=[[self.p]], episode_length=1,
                          horizon=self.flips, transitions_known=True, name=f"coin-flip:p={self.p}")


# --- a belief model -----------------------------------------------------------------------------
@component("belief", "fair-coin")
@attrs.frozen
class FairCoin:
    """A Beta(strength, strength) prior on every reward mean: the coin is believed fair."""

    target = "rewards"
    strength: float = param(10.0, "prior pseudo-count of heads and of tails", gt=0.0)

    def build(self, task) -> RewardBelief:
        return RewardBelief.beta_bernoulli(task, self.strength, self.strength)


# --- an agent -----------------------------------------------------------------------------------
class AlwaysQueryRandom(Agent):
    def __init__(self, task, seed):
        self.task = task
        self.rng = np.random.default_rng(seed)

    def action_info(self, t, state):
        return Decision(True, int(self.rng.integers(self.task.num_actions[state]))), {}


@component("agent", "always-query-random")
@attrs.frozen
class AlwaysQueryRandomConfig:
    """Uniformly random actions, querying every reward."""

    def build(self, task, seed, oracle=None):
        return AlwaysQueryRandom(task, seed)


# --- planner parts: numba kernels the search loop calls (see arlkit.search.parts) -------------
@kernel_jit
def expand_after_threshold(node_visits, depth, remaining, num_children, params):
    return EXPAND if node_visits >= params[0] else ROLLOUT


@kernel_jit
def select_least_visited(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params):
    """A deliberately plain rule: the least visited open edge (round robin)."""
    best_i, best_a, fewest = i_lo, 0, -1
    for i in range(i_lo, i_hi):
        for a in range(num_actions_s):
            n = tree.edge_visits[node, i, a]
            if fewest < 0 or n < fewest:
                best_i, best_a, fewest = i, a, n
    return best_i, best_a


@kernel_jit
def backup_mean_counting(tree, path, depth, leaf_return, discount, params):
    """The mean backup, also counting the backups it made in ``params[0]``."""
    params[0] += 1.0
    mean_backup(tree, path, depth, leaf_return, discount, params)


@kernel_jit
def choose_last_action(ws, params, s, num_actions_s):
    """A deliberately odd rollout: always the state's last action."""
    return num_actions_s - 1


@component("expansion", "coin-expand-always")
@attrs.frozen
class ExpandAlways:
    """Expand a leaf once it has `threshold` visits."""

    threshold: int = param(1, "rollouts before expansion", ge=1)

    def kernels(self, planner, task):
        return ExpansionKernels(expand_after_threshold, np.array([float(self.threshold)]))


@component("selection", "coin-select-round-robin")
@attrs.frozen
class SelectRoundRobin:
    """Follow the least visited edge."""

    def kernels(self, planner, task):
        return SelectionKernels(select_least_visited, np.zeros(1))


@component("backup", "coin-backup-counting")
@attrs.frozen
class BackupCounting:
    """The mean backup, counting its calls in its parameter vector."""

    def kernels(self, planner, task):
        return BackupKernels(backup_mean_counting, np.zeros(1))


@component("rollout", "coin-rollout-uniform")
@attrs.frozen
class RolloutUniform:
    """Roll out with the last available action (a stand-in for a plugin's own policy)."""

    def kernels(self, planner, task):
        return RolloutKernels(noop_prepare, noop_begin, choose_last_action, noop_learn, np.zeros(3), 1)


# --- query heuristics (the interface of arlkit.modelfree.heuristics.QueryHeuristic) ----------
class _QueryFirstN(QueryHeuristic):
    def __init__(self, n):
        self.n = n

    def query(self, t, s, a):
        return t < self.n


@component("query-heuristic", "coin-query-first")
@attrs.frozen
class QueryFirst:
    """Query the first n steps."""

    n: int = param(3, "steps to query", ge=0)

    def build(self, task, learner, rng):
        return _QueryFirstN(self.n)


class _QueryWhileUnsure(QueryHeuristic):
    """Reads the learner's evidence (``reward_count``, ``reward_sum``, ``scale``) and draws from
    the run's generator: the pattern docs/modelfree.md walks through."""

    name = "coin-query-unsure"

    def __init__(self, learner, tol, spot_check, rng):
        self.learner, self.tol, self.spot_check, self.rng = learner, tol, spot_check, rng

    def query(self, t, s, a):
        n = self.learner.reward_count[s][a]
        if n < 2:
            return True
        scale = self.learner.scale[s][a] or 1.0
        mean = self.learner.reward_sum[s][a] / n / scale
        if (mean * (1.0 - mean) / n) ** 0.5 > self.tol:  # the standard error of the mean
            return True
        return bool(self.rng.random() < self.spot_check)

    def explore_actions(self, s, actions):
        # Explore only the pairs it is still unsure about (none: act greedily).
        return [a for a in actions if self.learner.reward_count[s][a] < 2]


@component("query-heuristic", "coin-query-unsure")
@attrs.frozen
class QueryWhileUnsure:
    """Query a pair while the standard error of its mean observed reward exceeds tol; after
    that, spot-check it with probability spot_check."""

    tol: float = param(0.15, "query while the standard error of the pair's mean reward is above this", gt=0.0)
    spot_check: float = param(0.05, "probability of a query once the pair is known well enough", ge=0.0, le=1.0)

    def build(self, task, learner, rng):
        return _QueryWhileUnsure(learner, self.tol, self.spot_check, rng)


# --- an observer --------------------------------------------------------------------------------
class StepCounter(Observer):
    def __init__(self):
        self.steps = 0
        self.result = None

    def on_step(self, record, agent):
        self.steps += 1

    def on_run_end(self, result):
        self.result = result


@component("observer", "coin-step-counter")
@attrs.frozen
class StepCounterConfig:
    """Count the real steps of a run."""

    def build(self) -> Observer:
        return StepCounter()


# --- a report recorder --------------------------------------------------------------------------
class _KindsWriter:
    def record(self, path, name, outputs):
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(f"{name}: {' '.join(outputs)}\n")


@component("report-recorder", "report-kinds")
@attrs.frozen
class ReportKindsConfig:
    """Write the report kinds an experiment report holds to NAME.kinds.txt."""

    file_suffix = ".kinds.txt"

    def build(self):
        return _KindsWriter()


# --- a subcommand: `arlkit coin-toss --flips 10 --seed 1` -------------------------------------
def add_coin_toss(parser):
    parser.add_argument("--flips", type=int, default=10, help="number of tosses")
    parser.add_argument("--seed", type=int, default=0, help="seed")


def coin_toss(args):
    from arlkit.errors import ArlkitError

    if args.flips < 1:
        raise ArlkitError(f"coin-toss: --flips must be >= 1, got {args.flips}")
    heads = int((np.random.default_rng(args.seed).random(args.flips) < 0.5).sum())
    print(f"{heads} heads in {args.flips} tosses")
    return 0


# --- the hooks ----------------------------------------------------------------------------------
@hookimpl
def register_environments(register):
    register(CoinFlip)


@hookimpl
def register_beliefs(register):
    register(FairCoin)


@hookimpl
def register_agents(register):
    register(AlwaysQueryRandomConfig)


@hookimpl
def register_expansions(register):
    register(ExpandAlways)


@hookimpl
def register_selections(register):
    register(SelectRoundRobin)


@hookimpl
def register_backups(register):
    register(BackupCounting)


@hookimpl
def register_rollouts(register):
    register(RolloutUniform)


@hookimpl
def register_query_heuristics(register):
    register(QueryFirst)
    register(QueryWhileUnsure)


@hookimpl
def register_observers(register):
    register(StepCounterConfig)


@hookimpl
def register_report_recorders(register):
    register(ReportKindsConfig)


@hookimpl
def register_commands(register):
    register("coin-toss", add_coin_toss, coin_toss, "toss a fair coin (the example plugin's command)")
