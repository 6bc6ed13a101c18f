"""``arlkit evaluate``: an agent's gap to the Bayes-optimal policy, paired by problem draw.

N problems are drawn from the prior (every reward mean the prior leaves unknown, from its
Beta; transitions, scales and known means unchanged). The agent runs once on each, seeded by
(seed, draw), so the numbers do not depend on the number of worker processes; the
Bayes-optimal policy's exact expected return on the same draw comes from the forward
evaluation of :mod:`arlkit.exact` (no sampling). The report pairs them by draw:
``diff = mean(agent - Bayes)``, ``se = sd(agent - Bayes) / sqrt(N)``. The command
``arlkit evaluate`` is in :mod:`arlkit.exact.cli`.
"""

from __future__ import annotations

import math
import time
from typing import Callable

import attrs
import numpy as np

from arlkit.errors import ConfigError
from arlkit.workers import map_jobs

__all__ = ["EvaluateResult", "evaluate", "draw_problem"]


@attrs.frozen(eq=False)
class EvaluateResult:
    """The paired comparison of an agent with the Bayes-optimal policy.

    Fields:
        env, agent, reference: the specs (``reference``: the Bayes-optimal agent whose prior
            the problems are drawn from, default ``bayes-optimal``).
        episodes, steps, cost: the horizon and query cost of every draw.
        seed: the base seed; draw i uses (seed, i).
        returns: ``[N]`` the agent's return on each draw.
        queries: ``[N]`` its number of queries on each draw.
        bayes_returns: ``[N]`` the Bayes policy's exact expected return on each draw.
        bayes_queries: ``[N]`` its exact expected number of queries.
        prior_value: V*(prior), the Bayes-optimal expected return over the prior (discounted
            by the task's discount, usually 1): no agent's mean return can exceed it in
            expectation over draws.
        belief_states: the number of belief states the reference solved.
        wall_s: wall time of the whole evaluation.
    """

    env: str
    agent: str
    reference: str
    episodes: int
    steps: int
    cost: float
    seed: int
    returns: np.ndarray
    queries: np.ndarray
    bayes_returns: np.ndarray
    bayes_queries: np.ndarray
    prior_value: float
    belief_states: int
    wall_s: float = 0.0

    @property
    def draws(self) -> int:
        return int(self.returns.shape[0])

    @property
    def mean_return(self) -> float:
        return float(self.returns.mean())

    @property
    def mean_bayes(self) -> float:
        return float(self.bayes_returns.mean())

    @property
    def diff(self) -> float:
        """Mean over draws of (agent return - Bayes expected return); <= 0 in expectation."""
        return float((self.returns - self.bayes_returns).mean())

    @property
    def se(self) -> float:
        """Standard error of :attr:`diff`: SD of the paired differences / sqrt(N) (NaN for N = 1)."""
        if self.draws < 2:
            return float("nan")
        return float((self.returns - self.bayes_returns).std(ddof=1) / math.sqrt(self.draws))

    @property
    def ratio(self) -> float:
        """Agent mean return / Bayes mean return (NaN if the latter is 0)."""
        return self.mean_return / self.mean_bayes if self.mean_bayes != 0 else float("nan")

    def to_dict(self) -> dict:
        def num(x):
            return None if not math.isfinite(x) else float(x)

        return {"return": num(self.mean_return), "bayes_optimal": num(self.mean_bayes), "diff": num(self.diff),
                "se": num(self.se), "ratio": num(self.ratio), "queries": num(float(self.queries.mean())),
                "prior_value": num(self.prior_value), "draws": self.draws, "episodes": self.episodes,
                "agent": self.agent, "env": self.env, "steps": self.steps, "cost": self.cost, "seed": self.seed,
                "bayes_queries": num(float(self.bayes_queries.mean())), "reference": self.reference,
                "belief_states": self.belief_states}


def _draw_seeds(seed: int, i: int) -> tuple[np.random.Generator, int]:
    """The generator of draw i's reward means and the seed of the agent's run on it."""
    means_ss, run_ss = np.random.SeedSequence([int(seed), int(i)]).spawn(2)
    return np.random.default_rng(means_ss), int(run_ss.generate_state(1, dtype=np.uint32)[0])


def draw_problem(problem, rewards, rng: np.random.Generator):
    """``problem`` with every reward the prior ``rewards`` leaves unknown drawn from it
    (available pairs only): a Bernoulli mean from its Beta(alpha, beta), categorical level
    probabilities from their Dirichlet; everything else unchanged."""
    avail = problem.available_mask()
    unknown = avail & ~rewards.known
    if not hasattr(rewards, "alpha"):  # a categorical belief: Dirichlet draws over the levels
        g = rng.gamma(rewards.counts)
        total = g.sum(axis=-1, keepdims=True)
        top = (rewards.counts == rewards.counts.max(axis=-1, keepdims=True)).astype(float)
        drawn = np.where(total > 0, g / np.where(total > 0, total, 1.0), top / top.sum(axis=-1, keepdims=True))
        if problem.categorical:
            probs = problem.reward_probs.copy()
            probs[unknown] = drawn[unknown]
            return attrs.evolve(problem, reward_probs=probs)
        means = problem.reward_means.copy()
        means[unknown] = drawn[..., 1][unknown]  # the levels (0, scale): level 1 is a success
        return attrs.evolve(problem, reward_means=means)
    means = problem.reward_means.copy()
    drawn = rng.beta(rewards.alpha, rewards.beta)
    means[unknown] = drawn[unknown]
    return attrs.evolve(problem, reward_means=means)


def _run_draw(job):
    """One agent run (in a worker process or here): ``(return, queries)``."""
    from arlkit.registry import get_registry
    from arlkit.runner import run

    problem, agent_spec, run_seed = job
    result = run(problem, get_registry().config("agent", agent_spec), seed=run_seed, agent_name=agent_spec)
    return float(result.total_return), int(result.queries)


def evaluate(env, agent: str, *, episodes: int | None = None, steps: int | None = None, cost: float | None = None,
             draws: int = 100, seed: int = 0, workers: int = 1, reference: str = "bayes-optimal",
             progress: Callable[[int], None] | None = None) -> EvaluateResult:
    """Compare ``agent`` (a spec) with the Bayes-optimal policy on ``draws`` problems drawn
    from the prior of ``reference`` (``bayes-optimal``, or that agent with prior keys such as
    ``bayes-optimal:reward_alpha=1,reward_beta=1``) on ``env`` (a spec or an ARLProblem).
    ``progress(n)`` is called as runs finish."""
    from arlkit.registry import get_registry
    from arlkit.agents.base import build_belief

    from arlkit.limits import MAX_RUNS, MAX_WORKERS

    for name, value, low, high in (("draws", draws, 1, MAX_RUNS), ("workers", workers, 1, MAX_WORKERS),
                                   ("seed", seed, 0, None)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low or (
                high is not None and value > high):
            allowed = f">= {low}" if high is None else f"{low}..{high:,}"
            raise ConfigError(f"evaluate: {name} must be an integer {allowed}, got {value!r}")
    started = time.perf_counter()
    reg = get_registry()
    if isinstance(env, str):
        env_name = env
        problem = reg.config("environment", env).build()
    else:
        problem, env_name = env, getattr(env, "name", "custom")
    if episodes is not None or steps is not None or cost is not None:
        problem = problem.with_horizon(episodes=episodes, steps=steps, query_cost=cost)
    if not problem.transitions_known:
        raise ConfigError(f"evaluate: {env_name} does not reveal its transitions; the Bayes-optimal reference "
                          f"needs known transitions (e.g. late-fork:transitions=known, or a bandit)")
    reg.config("agent", agent)  # a bad agent spec fails here, in one line, before any run
    ref_config = reg.config("agent", reference)
    if not hasattr(ref_config, "solution"):
        raise ConfigError(f"evaluate: the reference {reference!r} is not an exact solver (use bayes-optimal)")
    task = problem.task()
    solution = ref_config.solution(task)
    prior = build_belief(reg, ref_config, task).rewards
    jobs, bayes_ret, bayes_q = [], np.zeros(draws), np.zeros(draws)
    for i in range(int(draws)):
        rng, run_seed = _draw_seeds(seed, i)
        drawn = draw_problem(problem, prior, rng)
        fwd = solution.evaluate(drawn.reward_probs if drawn.categorical else drawn.reward_means)
        bayes_ret[i], bayes_q[i] = fwd.expected_return, fwd.expected_queries
        jobs.append((drawn, agent, run_seed))
    results = map_jobs(_run_draw, jobs, int(workers), progress)
    return EvaluateResult(
        env=env_name, agent=agent, reference=reference, episodes=int(task.num_episodes), steps=int(task.horizon),
        cost=float(0.0 if task.regular_rl else task.query_cost), seed=int(seed),
        returns=np.array([r for r, _ in results], dtype=np.float64),
        queries=np.array([q for _, q in results], dtype=np.float64), bayes_returns=bayes_ret, bayes_queries=bayes_q,
        prior_value=solution.prior_value, belief_states=solution.num_states, wall_s=time.perf_counter() - started)
