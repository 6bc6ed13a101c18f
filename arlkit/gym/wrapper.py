"""Make any Gymnasium environment an Active RL one: the agent pays to see its reward."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from arlkit.errors import ConfigError
from arlkit.limits import MAX_MAGNITUDE

__all__ = ["ActiveRewardWrapper"]


class ActiveRewardWrapper(gymnasium.Wrapper, gymnasium.utils.RecordConstructorArgs):
    """``ActiveRewardWrapper(env, cost)``: each action becomes ``(query, action)``.

    The action space is ``MultiDiscrete([2, n])`` for a ``Discrete(n)`` environment (as
    :class:`~arlkit.gym.ARLEnv`), else ``Tuple((Discrete(2), env.action_space))``. The reward
    is the environment's reward minus ``cost`` when ``query`` is 1, and 0 when it is 0;
    ``info["reward"]`` is the environment's reward either way (for evaluation), with
    ``info["queried"]`` and ``info["cost"]``. Observations, termination and truncation are
    the environment's. ``cost`` is a number in ``[0, 10^6]``.
    """

    def __init__(self, env: gymnasium.Env, cost: float = 0.5):
        gymnasium.utils.RecordConstructorArgs.__init__(self, cost=cost)  # so that env.spec can remake it
        gymnasium.Wrapper.__init__(self, env)
        if isinstance(cost, bool) or not isinstance(cost, (int, float, np.integer, np.floating)) \
                or not (np.isfinite(cost) and 0 <= cost <= MAX_MAGNITUDE):
            raise ConfigError(f"ActiveRewardWrapper: cost must be a number >= 0 and <= {MAX_MAGNITUDE:,.0f}, "
                              f"got {cost!r}")
        self.cost = float(cost)
        inner = env.action_space
        self._discrete = isinstance(inner, spaces.Discrete)
        if self._discrete:
            self._start = int(inner.start)
            self.action_space = spaces.MultiDiscrete([2, int(inner.n)])
        else:
            self.action_space = spaces.Tuple((spaces.Discrete(2), inner))

    def step(self, action) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self._discrete:
            flat = np.asarray(action).ravel()
            if flat.shape != (2,) or not self.action_space.contains(flat.astype(np.int64)):
                raise ConfigError(f"ActiveRewardWrapper: an action is (query in 0..1, action in "
                                  f"0..{self.action_space.nvec[1] - 1}), got {action!r}")
            query, inner_action = bool(flat[0]), int(flat[1]) + self._start
        else:
            query, inner_action = bool(action[0]), action[1]
        obs, reward, terminated, truncated, info = self.env.step(inner_action)
        info = dict(info)
        info.update({"reward": float(reward), "queried": query, "cost": self.cost if query else 0.0})
        return obs, (float(reward) - self.cost) if query else 0.0, terminated, truncated, info
