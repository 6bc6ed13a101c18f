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
from arlkit.errors import exception_line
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


def _agent_owner(agent_config, registry) -> tuple[str, bool]:
    """How messages name the agent (``agent 'x' (plugin 'p')``) and whether a third-party
    plugin provides it (whose exceptions become one line; a built-in's keep their traceback)."""
    from arlkit.registry import BUILTIN_DISTRIBUTION, get_registry

    name = getattr(type(agent_config), "component_name", None) or type(agent_config).__name__
    reg = registry or get_registry()
    comp = reg.components("agent").get(name)
    if comp is None or comp.config is not type(agent_config):
        return f"agent {name!r}", True  # built outside the registry: not arlkit's
    third_party = dict(reg.plugins).get(comp.plugin) != BUILTIN_DISTRIBUTION
    return f"agent {name!r} (plugin {comp.plugin!r})", third_party


def _checked_decision(decision, num_actions: int, who: str, t: int) -> tuple[bool, int]:
    """``(query, action)`` from an agent's decision, refusing (one line) a query flag that is
    not 0/1 or an action that is not an integer in ``0..num_actions - 1`` (NaN, say)."""
    try:
        raw_query, raw_action = decision[0], decision[1]
    except Exception:
        raise ArlkitError(f"{who} returned {decision!r} at step {t}, not a (query, action) pair") from None
    if isinstance(raw_action, (bool, np.bool_)) or not isinstance(raw_action, (int, np.integer)):
        if not (isinstance(raw_action, (float, np.floating)) and float(raw_action).is_integer()):
            raise ArlkitError(f"{who} returned the action {raw_action!r} at step {t}, not an integer")
    action = int(raw_action)
    if not 0 <= action < num_actions:
        raise ArlkitError(f"{who} returned the action {action} at step {t}, outside 0..{num_actions - 1}")
    if raw_query not in (0, 1):  # True/False, numpy's bools, 0/1 (NaN is neither)
        raise ArlkitError(f"{who} returned the query flag {raw_query!r} at step {t}, not 0/1 or a bool")
    return bool(raw_query), action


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
    watchers = ObserverSet(observers, observer_errors)
    try:
        return _run(problem, agent_config, seed, agent_name, watchers, registry, progress)
    except BaseException as err:
        # Each discards what it wrote for this run (the recorder its temporary file); after an
        # observer's failure the others have ended with the steps done, and keep what they wrote.
        ended = {id(ob) for ob in watchers.active} if isinstance(err, ObserverError) else set()
        for ob in observers:
            if id(ob) in ended:
                continue
            try:
                abort = getattr(ob, "on_run_abort", None)  # a plugin's observer need not subclass Observer
                if callable(abort):
                    abort()
            except Exception:  # the run's own error is the one to report
                pass
        raise


def _run(problem, agent_config, seed, agent_name, watchers: ObserverSet, registry, progress) -> RunResult:
    from arlkit.spec import format_spec

    observers = list(watchers)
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
        # The evidence (root statistics, the tree, copies of q_m and the posterior) is built only
        # for an observer that reads it; otherwise the agent's act() decides, the same decision.
        want_info = any(getattr(ob, "wants_evidence", True) for ob in observers)
        state = int(problem.start_state)
        ret = 0.0
        who, third_party = _agent_owner(agent_config, registry)
        num_actions = problem.num_actions
        for t in range(T):
            try:
                if want_info:
                    decision, info = agent.action_info(t, state)
                else:
                    decision = agent.act(t, state)
            except (ArlkitError, KeyboardInterrupt):
                raise
            except Exception as err:
                if not third_party:  # a built-in agent's exception is a bug: keep its traceback
                    raise
                raise ArlkitError(f"{who} failed at step {t}: {exception_line(err)}") from err
            query, action = _checked_decision(decision, int(num_actions[state]), who, t)
            if want_info:
                watchers.call("on_decision", t, state, decision, info)
            if problem.regular_rl:
                query = False
            out = problem.step(t, state, query, action, env_rng)
            try:
                agent.observe(t, state, Decision(query, action), out.observed_reward, out.next_state, out.episode_end)
            except (ArlkitError, KeyboardInterrupt):
                raise
            except Exception as err:
                if not third_party:
                    raise
                raise ArlkitError(f"{who} failed at step {t} (in observe): {exception_line(err)}") from err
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
