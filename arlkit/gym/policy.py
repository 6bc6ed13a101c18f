"""An arlkit agent in a Gymnasium loop: :class:`Policy`.

    env = gymnasium.make("arlkit/LateFork-v0", n=2, episodes=10)
    policy = arlkit.gym.Policy("bamcp++:sims=2000", env)
    obs, info = env.reset(seed=0)
    policy.reset(seed=0, info=info)
    done = False
    while not done:
        action = policy.act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        policy.observe(obs, reward, terminated, truncated, info)
        done = terminated or truncated

The policy builds the agent from the environment's :class:`~arlkit.TaskSpec` (what an agent
may know: never the unknown reward means) and turns each Gymnasium step into the agent's
``observe(t, state, decision, observed_reward, next_state, episode_end)``: the reward is
given to the agent only when it paid to see it (``reward + cost`` after a query; ``None``
otherwise), never ``info["reward"]``. It plays an :class:`~arlkit.gym.ARLEnv` (from
``gymnasium.make("arlkit/...")``, wrapped or not), in either episode mode: with
``episode_per_reset=True`` the agent (its belief) lives on across the run's resets, and a
reset whose ``info["new_run"]`` is true builds a fresh one.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from arlkit.agents.base import Decision
from arlkit.errors import ConfigError

__all__ = ["Policy"]


def _arl_env(env):
    from arlkit.gym.env import ARLEnv

    inner = getattr(env, "unwrapped", env)
    if not isinstance(inner, ARLEnv):
        raise ConfigError(f"Policy plays an arlkit environment (gymnasium.make('arlkit/...')), got "
                          f"{type(inner).__name__}")
    return inner


class Policy:
    """Drive an arlkit agent (a spec such as ``"bamcp++:sims=2000"``, or a config from
    :func:`arlkit.make_agent_config`) in a Gymnasium loop on ``env`` (an arlkit environment).

    * :meth:`reset` ``(seed=None, info=None)``: build the agent for a new run (seeded by
      ``seed``; a reset's ``info`` without ``new_run`` keeps the agent);
    * :meth:`act` ``(obs)``: the action for ``env.step``: ``[query, a]`` (``a`` alone in
      regular RL); :attr:`last_info` holds the agent's evidence (root Q, visits, tree);
    * :meth:`observe` ``(obs, reward, terminated, truncated, info)``: what ``env.step`` returned.
    """

    def __init__(self, agent, env):
        from arlkit.registry import get_registry

        self.registry = get_registry()
        self.config = self.registry.config("agent", agent) if isinstance(agent, str) else agent
        self.env = env
        self._arl = _arl_env(env)
        self.task = self._arl.problem.task()
        self.agent = None
        self.t = 0
        self.last_info: dict[str, Any] = {}
        self._pending: tuple[int, Decision] | None = None

    def reset(self, seed: int | None = None, info: dict | None = None) -> None:
        """Start a run: a fresh agent (seed ``seed``, default 0), unless ``info`` (the env's
        reset info) says the run goes on (``new_run`` false, with ``episode_per_reset``)."""
        if info is not None and not info.get("new_run", True) and self.agent is not None:
            self._pending = None
            return
        from arlkit.registry import build_component

        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ConfigError(f"Policy.reset: seed must be an integer >= 0, got {seed!r}")
        oracle = self._arl.problem if getattr(self.config, "needs_oracle", False) else None
        self.agent = build_component(self.config, self.task, int(seed or 0), oracle=oracle, registry=self.registry)
        self.t = 0
        self._pending = None

    def act(self, obs) -> np.ndarray:
        """The agent's decision at state ``obs`` as an action of ``env``."""
        if self.agent is None:
            raise ConfigError("Policy.act before Policy.reset: call policy.reset(seed, info) after env.reset")
        state = int(obs)
        decision, self.last_info = self.agent.action_info(self.t, state)
        query, action = bool(decision[0]) and not self.task.regular_rl, int(decision[1])
        self._pending = (state, Decision(query, action))
        return np.array([action]) if self._arl.regular_rl else np.array([int(query), action])

    def observe(self, obs, reward: float, terminated: bool, truncated: bool, info: dict) -> None:
        """Tell the agent what the step showed: the reward only if it was observed."""
        if self._pending is None:
            raise ConfigError("Policy.observe without Policy.act: observe each step's outcome once, after act")
        state, decision = self._pending
        if self.task.regular_rl:
            observed = float(reward)
        elif info.get("queried"):
            observed = float(reward) + float(info.get("cost", 0.0))
        else:
            observed = None
        taken = Decision(decision.query, int(info.get("action", decision.action)))
        self.agent.observe(self.t, state, taken, observed, int(obs), bool(info.get("episode_end", False)))
        self.t += 1
        self._pending = None
