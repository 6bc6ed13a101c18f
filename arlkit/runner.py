"""Run one agent on one problem: the real-environment loop."""

from __future__ import annotations

import time
from typing import Any, Sequence

import attrs
import numpy as np

from arlkit.agents.base import Decision
from arlkit.errors import ArlkitError
from arlkit.observers import Observer, ObserverError, ObserverSet, StepRecord
from arlkit.problem import ARLProblem
from arlkit.registry import build_component

__all__ = ["RunResult", "run", "derive_seeds"]


@attrs.frozen(eq=False)
class RunResult:
    """The outcome of one run. Per-step arrays have shape ``[steps]``."""

    env: str
    agent: str
    seed: int
    total_return: float
    earned: float
    queries: int
    steps: int
    wall_s: float
    states: np.ndarray
    actions: np.ndarray
    queried: np.ndarray
    rewards: np.ndarray
    query_cost: float
    extra: dict = attrs.field(factory=dict)

    def to_dict(self, per_step: bool = False) -> dict[str, Any]:
        out = {"env": self.env, "agent": self.agent, "seed": self.seed, "return": self.total_return,
               "earned": self.earned, "queries": self.queries, "steps": self.steps,
               "query_cost": self.query_cost, "wall_s": round(self.wall_s, 4)}
        if per_step:
            out["queried"] = self.queried.astype(int).tolist()
            out["actions"] = self.actions.tolist()
            out["states"] = self.states.tolist()
            out["rewards"] = self.rewards.tolist()
        out.update({k: v for k, v in self.extra.items() if k not in out})  # the run's own fields win
        return out


def derive_seeds(seed: int) -> tuple[np.random.Generator, int]:
    """The environment's generator and the agent's integer seed, both from the run seed."""
    env_ss, agent_ss = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(env_ss), int(agent_ss.generate_state(1, dtype=np.uint32)[0])


def run(problem: ARLProblem, agent_config, *, seed: int = 0, agent_name: str | None = None,
        observers: Sequence[Observer] = (), registry=None, progress=None, observer_errors: str = "stop") -> RunResult:
    """Run ``agent_config`` on ``problem`` for the problem's horizon.

    The agent is built from the problem's :meth:`~arlkit.ARLProblem.task` view, never the
    problem itself (unless its config sets ``needs_oracle``). ``progress``, if given, is
    called as ``progress(t + 1, horizon)`` after each step. The loop returns to Python after
    every step, so Ctrl-C (``KeyboardInterrupt``) ends a long run at once; the horizon is at
    most ``arlkit.limits.MAX_STEPS``, so the per-step arrays stay bounded.

    An observer that raises is isolated (:class:`arlkit.observers.ObserverSet`):
    ``observer_errors="stop"`` ends the run with an :class:`~arlkit.observers.ObserverError`
    naming it, after the other observers' ``on_run_end`` got the steps done so far;
    ``"warn"`` drops it with a warning line and runs on.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ArlkitError(f"seed must be an integer >= 0, got {seed!r}")
    from arlkit.spec import format_spec

    watchers = ObserverSet(observers, observer_errors)
    name = agent_name or format_spec(getattr(agent_config, "component_name", "agent"), agent_config)
    env_rng, agent_seed = derive_seeds(int(seed))
    task = problem.task()
    oracle = problem if getattr(agent_config, "needs_oracle", False) else None
    started = time.perf_counter()
    # A plugin's build() that raises or returns no agent is one line naming the plugin.
    agent = build_component(agent_config, task, agent_seed, oracle=oracle, registry=registry)
    if watchers and hasattr(agent, "attach_observers"):
        agent.attach_observers(watchers)
    T = problem.horizon
    states = np.zeros(T, dtype=np.int64)
    actions = np.zeros(T, dtype=np.int64)
    queried = np.zeros(T, dtype=np.bool_)
    rewards = np.zeros(T)
    c = 0.0 if problem.regular_rl else problem.query_cost

    def result_of(steps: int) -> RunResult:
        earned = float(rewards[:steps].sum())
        nq = int(queried[:steps].sum())
        return RunResult(env=problem.name, agent=name, seed=int(seed), total_return=earned - c * nq, earned=earned,
                         queries=nq, steps=steps, wall_s=time.perf_counter() - started, states=states[:steps],
                         actions=actions[:steps], queried=queried[:steps], rewards=rewards[:steps], query_cost=c,
                         extra=dict(agent.summary() or {}))

    info_run = {"env": problem.name, "agent": name, "seed": int(seed), "task": task, "horizon": T,
                "agent_config": agent_config}
    done = 0  # real steps completed
    try:
        watchers.call("on_run_start", info_run)
        want_info = bool(observers)
        state = int(problem.start_state)
        ret = 0.0
        for t in range(T):
            if want_info:
                decision, info = agent.action_info(t, state)
                watchers.call("on_decision", t, state, decision, info)
            else:
                decision = agent.act(t, state)
            query, action = bool(decision[0]), int(decision[1])
            if problem.regular_rl:
                query = False
            out = problem.step(t, state, query, action, env_rng)
            agent.observe(t, state, Decision(query, action), out.observed_reward, out.next_state, out.episode_end)
            states[t], actions[t], queried[t], rewards[t] = state, action, query, out.reward
            ret += out.reward - (c if query else 0.0)
            done = t + 1
            if watchers:
                rec = StepRecord(t, state, query, action, out.reward, out.observed_reward, out.next_state,
                                 out.episode_end, ret)
                watchers.call("on_step", rec, agent)
            if progress is not None:
                progress(t + 1, T)
            state = out.next_state
    except ObserverError as err:
        # The others end as a run of the steps done would: what they wrote stays complete.
        watchers.call("on_run_end", result_of(done), stop=False)
        raise ObserverError(f"{err}; the run stopped after {done} of {T} steps, and the other observers ended "
                            f"with those (--observer-errors=warn runs on without it)") from None
    result = result_of(T)
    watchers.call("on_run_end", result)
    return result
