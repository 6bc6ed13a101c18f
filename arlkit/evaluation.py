"""``arlkit evaluate``: an agent's gap to the Bayes-optimal policy, paired by problem draw.

N problems are drawn from the prior (every reward mean the prior leaves unknown, from its
Beta; transitions, scales and known means unchanged). The agent runs once on each, seeded by
(seed, draw), so the numbers do not depend on the number of worker processes; the
Bayes-optimal policy's exact expected return on the same draw comes from the forward
evaluation of :mod:`arlkit.exact` (no sampling). The report pairs them by draw:
``diff = mean(agent - Bayes)``, ``se = sd(agent - Bayes) / sqrt(N)``. The command
``arlkit evaluate`` is in :mod:`arlkit.cli.evaluate`.

Several agents (:func:`evaluate_agents`) run on the same draws with the same run seed on
each, so their returns pair by draw twice over (the problem and the environment's random
stream): :meth:`Comparison.paired` is each agent's mean per-draw difference to the first,
with its SE and a 95 % Student-t interval. :func:`ablate` swaps each part of a planner spec
that differs from its preset back to the preset's part, one at a time, and evaluates every
variant that way: which part moves the ratio and the queries.
"""

from __future__ import annotations

import math
import time
from typing import Callable

import attrs
import numpy as np

from arlkit.errors import ConfigError
from arlkit.workers import map_jobs

__all__ = ["EvaluateResult", "evaluate", "draw_problem", "evaluate_agents", "Comparison", "PairedDifference",
           "ablate", "ablation_variants", "Ablation", "t_quantile_975", "draw_seeds"]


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

    def to_dict(self, per_draw: bool = False) -> dict:
        """The summary as JSON-ready numbers (NaN as None); ``per_draw`` adds the arrays
        ``returns``, ``queries``, ``bayes_returns`` and ``bayes_queries`` (draw i at index i)."""
        out = {"return": num(self.mean_return), "bayes_optimal": num(self.mean_bayes), "diff": num(self.diff),
               "se": num(self.se), "ratio": num(self.ratio), "queries": num(float(self.queries.mean())),
               "prior_value": num(self.prior_value), "draws": self.draws, "episodes": self.episodes,
               "agent": self.agent, "env": self.env, "steps": self.steps, "cost": self.cost, "seed": self.seed,
               "bayes_queries": num(float(self.bayes_queries.mean())), "reference": self.reference,
               "belief_states": self.belief_states}
        if per_draw:
            out["per_draw"] = {"returns": self.returns.tolist(), "queries": self.queries.tolist(),
                               "bayes_returns": self.bayes_returns.tolist(),
                               "bayes_queries": self.bayes_queries.tolist()}
        return out


def num(x) -> float | None:
    """``x`` as a JSON number, or None when it is not finite."""
    return None if not math.isfinite(x) else float(x)


#: Student t's 0.975 quantile for 1..30 degrees of freedom (the standard table).
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145,
         2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048,
         2.045, 2.042)


def t_quantile_975(df: int) -> float:
    """Student t's 0.975 quantile with ``df`` degrees of freedom: the table up to 30, then
    the Cornish-Fisher expansion about the normal quantile (error below 1e-4 from 30 on)."""
    if df < 1:
        return math.nan
    if df <= len(_T975):
        return _T975[df - 1]
    z = 1.959963984540054
    return (z + (z ** 3 + z) / (4 * df) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * df ** 2)
            + (3 * z ** 7 + 19 * z ** 5 + 17 * z ** 3 - 15 * z) / (384 * df ** 3))


@attrs.frozen
class PairedDifference:
    """Mean over draws of ``returns_k - returns_first`` (the same draw and run seed), its SE
    (SD of the differences / sqrt(N)) and the 95 % Student-t interval (NaN for N = 1)."""

    mean: float
    se: float
    low: float
    high: float
    draws: int

    def to_dict(self) -> dict:
        return {"mean": num(self.mean), "se": num(self.se), "low": num(self.low), "high": num(self.high),
                "draws": self.draws}


@attrs.frozen(eq=False)
class Comparison:
    """Several agents evaluated on the same draws and run seeds: ``results[k]`` is agent k's
    :class:`EvaluateResult` (every one with the same ``bayes_returns``), ``labels[k]`` its name."""

    results: tuple
    labels: tuple
    wall_s: float = 0.0

    def __len__(self) -> int:
        return len(self.results)

    def paired(self, k: int) -> PairedDifference:
        """Agent k's paired difference in return to the first agent."""
        d = self.results[k].returns - self.results[0].returns
        n = int(d.shape[0])
        mean = float(d.mean())
        if n < 2:
            return PairedDifference(mean, math.nan, math.nan, math.nan, n)
        se = float(d.std(ddof=1) / math.sqrt(n))
        half = t_quantile_975(n - 1) * se
        return PairedDifference(mean, se, mean - half, mean + half, n)

    def to_dict(self, per_draw: bool = False) -> dict:
        first = self.results[0]
        agents = []
        for k, (res, label) in enumerate(zip(self.results, self.labels)):
            row = {"label": label, **{key: v for key, v in res.to_dict(per_draw).items()
                                      if key not in ("env", "episodes", "steps", "cost", "seed", "reference",
                                                     "bayes_optimal", "bayes_queries", "prior_value",
                                                     "belief_states")}}
            row.pop("per_draw", None)
            if per_draw:
                row["per_draw"] = {"returns": res.returns.tolist(), "queries": res.queries.tolist()}
            if k:
                row["paired_to_first"] = self.paired(k).to_dict()
            agents.append(row)
        out = {"env": first.env, "episodes": first.episodes, "steps": first.steps, "cost": first.cost,
               "seed": first.seed, "draws": first.draws, "reference": first.reference,
               "bayes_optimal": num(first.mean_bayes), "bayes_queries": num(float(first.bayes_queries.mean())),
               "prior_value": num(first.prior_value), "belief_states": first.belief_states, "agents": agents}
        if per_draw:
            out["per_draw"] = {"bayes_returns": first.bayes_returns.tolist(),
                               "bayes_queries": first.bayes_queries.tolist()}
        return out


def draw_seeds(seed: int, i: int) -> tuple[np.random.Generator, int]:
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
    """One draw's agent runs (in a worker process or here): ``[(return, queries), ...]``. The
    job carries the agents' parsed configs, so no draw parses a spec again."""
    from arlkit.runner import run

    problem, configs, agent_specs, run_seed = job
    out = []
    for config, spec in zip(configs, agent_specs):
        result = run(problem, config, seed=run_seed, agent_name=spec)
        out.append((float(result.total_return), int(result.queries)))
    return out


def evaluate(env, agent: str, *, episodes: int | None = None, steps: int | None = None, cost: float | None = None,
             draws: int = 100, seed: int = 0, workers: int = 1, reference: str = "bayes-optimal",
             progress: Callable[[int], None] | None = None) -> EvaluateResult:
    """Compare ``agent`` (a spec) with the Bayes-optimal policy on ``draws`` problems drawn
    from the prior of ``reference`` (``bayes-optimal``, or that agent with prior keys such as
    ``bayes-optimal:reward_alpha=1,reward_beta=1``) on ``env`` (a spec or an ARLProblem).
    ``progress(n)`` is called as runs finish."""
    return evaluate_agents(env, [agent], episodes=episodes, steps=steps, cost=cost, draws=draws, seed=seed,
                           workers=workers, reference=reference, progress=progress).results[0]


def evaluate_agents(env, agents, *, labels=None, episodes: int | None = None, steps: int | None = None,
                    cost: float | None = None, draws: int = 100, seed: int = 0, workers: int = 1,
                    reference: str = "bayes-optimal", progress: Callable[[int], None] | None = None) -> Comparison:
    """:func:`evaluate` for every agent spec in ``agents`` on the same draws, each draw's
    agents with the same run seed: a :class:`Comparison` (``labels``: the agents' names,
    default their specs). ``progress(n)`` is called as draws finish (n per draw)."""
    from arlkit.registry import get_registry
    from arlkit.agents.base import build_belief

    from arlkit.limits import MAX_RUNS, MAX_WORKERS

    for name, value, low, high in (("draws", draws, 1, MAX_RUNS), ("workers", workers, 1, MAX_WORKERS),
                                   ("seed", seed, 0, None)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low or (
                high is not None and value > high):
            allowed = f">= {low}" if high is None else f"{low}..{high:,}"
            raise ConfigError(f"evaluate: {name} must be an integer {allowed}, got {value!r}")
    agents = list(agents)
    if not agents or not all(isinstance(a, str) for a in agents):
        raise ConfigError(f"evaluate: agents must be a non-empty list of agent specs, got {agents!r}")
    labels = list(agents if labels is None else labels)
    if len(labels) != len(agents):
        raise ConfigError(f"evaluate: {len(labels)} labels for {len(agents)} agents: give one label per agent")
    repeated = sorted({lab for lab in labels if labels.count(lab) > 1})
    if repeated:
        raise ConfigError(f"evaluate: the agent {repeated[0]!r} is given twice; name each agent once "
                          f"(--label NAME=SPEC tells two of the same spec apart)")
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
    # Each spec parsed once: a bad one fails here, in one line, before any run.
    configs = tuple(reg.config("agent", agent) for agent in agents)
    ref_config = reg.config("agent", reference)
    if not hasattr(ref_config, "solution"):
        raise ConfigError(f"evaluate: the reference {reference!r} is not an exact solver (use bayes-optimal)")
    task = problem.task()
    solution = ref_config.solution(task)
    prior = build_belief(reg, ref_config, task).rewards
    jobs, bayes_ret, bayes_q = [], np.zeros(draws), np.zeros(draws)
    for i in range(int(draws)):
        rng, run_seed = draw_seeds(seed, i)
        drawn = draw_problem(problem, prior, rng)
        fwd = solution.evaluate(drawn.reward_probs if drawn.categorical else drawn.reward_means)
        bayes_ret[i], bayes_q[i] = fwd.expected_return, fwd.expected_queries
        jobs.append((drawn, configs, tuple(agents), run_seed))
    per_draw = map_jobs(_run_draw, jobs, int(workers),
                        None if progress is None else (lambda n: progress(n * len(agents))))
    wall = time.perf_counter() - started
    results = tuple(EvaluateResult(
        env=env_name, agent=agent, reference=reference, episodes=int(task.num_episodes), steps=int(task.horizon),
        cost=float(0.0 if task.regular_rl else task.query_cost), seed=int(seed),
        returns=np.array([runs[k][0] for runs in per_draw], dtype=np.float64),
        queries=np.array([runs[k][1] for runs in per_draw], dtype=np.float64), bayes_returns=bayes_ret,
        bayes_queries=bayes_q, prior_value=solution.prior_value, belief_states=solution.num_states, wall_s=wall)
        for k, agent in enumerate(agents))
    return Comparison(results, tuple(labels), wall)


@attrs.frozen
class Ablation:
    """:func:`ablate`'s answer: ``comparison`` holds the spec first and then one variant per
    swapped part (``swaps[k]``: ``(slot key, the spec's part, the preset's part)`` of the
    comparison's agent k + 1)."""

    spec: str
    preset: str
    swaps: tuple
    comparison: Comparison

    def moved(self, k: int) -> tuple[float, float]:
        """Swap k's change of the ratio to Bayes-optimal and of the mean queries (variant - spec)."""
        base, var = self.comparison.results[0], self.comparison.results[k + 1]
        return var.ratio - base.ratio, float(var.queries.mean() - base.queries.mean())

    def most(self, which: str) -> int:
        """The swap that moves ``which`` (``ratio`` or ``queries``) most in size."""
        col = 0 if which == "ratio" else 1
        sizes = [abs(self.moved(k)[col]) for k in range(len(self.swaps))]
        return int(np.nanargmax(sizes)) if not all(math.isnan(x) for x in sizes) else 0


def _part_text(part) -> str:
    """``delayed (k=4)``: the part and the keys it sets away from the part's own defaults."""
    from arlkit.compose import part_name, part_values
    from arlkit.params import config_fields
    from arlkit.spec import field_default, value_text

    name = part_name(part)
    baseline = {} if name == "auto" else {a.name: field_default(a) for a in config_fields(type(part))}
    keys = [f"{k}={value_text(v, short=True)}" for k, v in part_values(part).items() if k not in baseline or baseline[k] != v]
    return name + (f" ({','.join(keys)})" if keys else "")


def ablation_variants(spec: str, registry=None) -> tuple[str, list[tuple[tuple[str, str, str], str]]]:
    """``(preset name, [((slot key, spec's part, preset's part), variant spec), ...])``: for each
    part of the agent spec that differs from its preset's (the part or any of its keys), the spec
    with that one part back to the preset's default part and defaults."""
    from arlkit.compose import default_part, resolved_parts
    from arlkit.registry import get_registry
    from arlkit.spec import format_spec, parse_spec

    reg = registry or get_registry()
    name, _ = parse_spec(spec, what="agent")
    config = reg.config("agent", spec)
    slots = getattr(type(config), "part_slots", ())
    if not slots:
        raise ConfigError(f"evaluate --ablate: agent {name!r} is not composed of parts (a planner such as bamcp++ "
                          f"is); nothing to swap")
    chosen = resolved_parts(config, reg)
    out = []
    for slot in slots:
        mine = chosen[slot.key]
        default = default_part(slot, reg)
        if mine == default:  # a key spelled out at its default changes nothing
            continue
        variant = attrs.evolve(config, parts=chosen.replace(**{slot.key: default}))
        text = format_spec(name, variant)
        if reg.config("agent", text) != variant:  # format_spec must spell the variant exactly
            raise ConfigError(f"evaluate --ablate: cannot write {name!r} with {slot.key}={slot.default} as a spec")
        out.append(((slot.key, _part_text(mine), _part_text(default)), text))
    if not out:
        raise ConfigError(f"evaluate --ablate: {spec!r} uses every one of {name}'s default parts, so there is "
                          f"nothing to swap; give a spec with parts of your own, e.g. {name}:selection=minmax")
    return name, out


def ablate(env, spec: str, *, episodes: int | None = None, steps: int | None = None, cost: float | None = None,
           draws: int = 100, seed: int = 0, workers: int = 1, reference: str = "bayes-optimal",
           progress: Callable[[int], None] | None = None) -> Ablation:
    """Evaluate ``spec`` and, on the same draws and run seeds, each variant of it with one part
    swapped back to its preset's (:func:`ablation_variants`): which part moves the ratio to
    Bayes-optimal and the queries most."""
    preset, variants = ablation_variants(spec)
    labels = [spec] + [f"{key}={part}" for (key, _, part), _ in variants]
    comparison = evaluate_agents(env, [spec] + [text for _, text in variants], labels=labels, episodes=episodes,
                                 steps=steps, cost=cost, draws=draws, seed=seed, workers=workers,
                                 reference=reference, progress=progress)
    return Ablation(spec, preset, tuple(swap for swap, _ in variants), comparison)
