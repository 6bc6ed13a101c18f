"""An arlkit problem as a ``gymnasium.Env``, and every arlkit environment as a Gymnasium id.

One Gymnasium episode is one arlkit **run**: the problem's whole horizon, all its episodes
(an ARL agent's value of a query depends on how many episodes are left, so the run is the
task). It starts in ``start_state``; after the last step of each of the problem's episodes
the state is reset to ``start_state`` (``info["episode_end"]`` says so), and after the
horizon the Gymnasium episode is truncated (a time limit, not a terminal state). Each step
takes ``action = (query, a)``:

* ``reward``: the observed reward minus the query cost ``c`` if ``query == 1``, else 0 (the
  agent sees nothing and pays nothing); in a regular-RL problem every reward is observed and
  free, so ``reward`` is the reward and the query flag is ignored;
* ``info``: ``reward`` (the reward earned, observed or not: for evaluation only),
  ``queried``, ``cost`` (what this step paid), ``action`` (the action taken),
  ``action_mask`` (int8 ``[A]``: the actions of the next state), ``episode_end`` (this step
  ended one of the problem's episodes) and ``t`` (the steps taken in the run).

States with fewer actions than ``A`` take an action they lack as ``a mod num_actions[s]``
(an action space cannot depend on the state; ``info["action"]`` says which was taken).
"""

from __future__ import annotations

import functools
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from arlkit.errors import ConfigError
from arlkit.problem import ARLProblem

__all__ = ["ARLEnv", "register_envs", "gym_id", "make_env"]

#: Name parts written in capitals in a Gymnasium id (``random-mdp`` -> ``RandomMDP``).
_ACRONYMS = {"mdp": "MDP"}

#: arlkit environments that get no Gymnasium id: ``gym`` wraps a Gymnasium environment already.
_SKIPPED = ("gym",)


class ARLEnv(gymnasium.Env):
    """An :class:`~arlkit.ARLProblem` as a Gymnasium environment (module docstring).

    Spaces: ``observation_space = Discrete(S)``, ``action_space = MultiDiscrete([2, A])``.
    ``problem`` is the wrapped problem; ``spec_text`` the arlkit spec that built it.
    """

    metadata = {"render_modes": []}

    def __init__(self, problem: ARLProblem, spec_text: str = "", render_mode: str | None = None):
        if render_mode is not None:
            raise ConfigError(f"ARLEnv renders nothing; render_mode must be None, got {render_mode!r}")
        self.problem = problem
        self.spec_text = spec_text or problem.name
        self.render_mode = None
        S, A = problem.num_states, problem.max_actions
        self.observation_space = spaces.Discrete(S)
        self.action_space = spaces.MultiDiscrete([2, A])
        self._num_actions = problem.num_actions.astype(np.int64)
        self._cost = 0.0 if problem.regular_rl else float(problem.query_cost)
        self._t = 0
        self._state = int(problem.start_state)

    def _mask(self, state: int) -> np.ndarray:
        return (np.arange(self.problem.max_actions) < self._num_actions[state]).astype(np.int8)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        self._t = 0
        self._state = int(self.problem.start_state)
        return self._state, {"action_mask": self._mask(self._state), "episode_end": False, "t": 0}

    def step(self, action) -> tuple[int, float, bool, bool, dict[str, Any]]:
        flat = np.asarray(action).ravel()
        if flat.shape != (2,) or not self.action_space.contains(flat.astype(np.int64)):
            raise ConfigError(f"{self.spec_text}: an action is (query in 0..1, action in 0..{self.problem.max_actions - 1}),"
                              f" got {action!r}")
        query, a = bool(flat[0]), int(flat[1])
        state = self._state
        taken = a % int(self._num_actions[state])
        out = self.problem.step(self._t, state, query, taken, self.np_random)
        queried = query and not self.problem.regular_rl
        if self.problem.regular_rl:
            reward = float(out.reward)
        elif queried:
            reward = float(out.observed_reward) - self._cost
        else:
            reward = 0.0
        self._t += 1
        truncated = self._t >= self.problem.horizon
        self._state = int(out.next_state)
        info = {"reward": float(out.reward), "queried": queried, "cost": self._cost if queried else 0.0,
                "action": taken, "action_mask": self._mask(self._state), "episode_end": bool(out.episode_end),
                "t": self._t}
        return self._state, reward, False, truncated, info


def gym_id(name: str) -> str:
    """The Gymnasium id of the arlkit environment ``name``: ``late-fork`` -> ``arlkit/LateFork-v0``."""
    parts = [_ACRONYMS.get(p, p[:1].upper() + p[1:]) for p in name.replace("_", "-").split("-") if p]
    return f"arlkit/{''.join(parts)}-v0"


def make_env(arlkit_name: str, cost: float | None = None, render_mode: str | None = None, **keys) -> ARLEnv:
    """The entry point of every ``arlkit/...`` id: the environment ``arlkit_name`` built from
    the spec keys ``keys`` (Python values, checked as spec values are), with query cost
    ``cost`` (``None``: the environment's)."""
    from arlkit.registry import get_registry
    from arlkit.spec import config_from_values, format_spec

    comp = get_registry().get("environment", arlkit_name)
    config = config_from_values(comp.config, keys, owner=arlkit_name)
    problem = config.build()
    if cost is not None:
        problem = problem.with_horizon(query_cost=cost)
    return ARLEnv(problem, spec_text=format_spec(arlkit_name, config), render_mode=render_mode)


def register_envs(registry=None) -> list[str]:
    """Register every arlkit environment (built-in or plugin; not ``gym``) with Gymnasium as
    ``arlkit/<Name>-v0``; keyword arguments of ``gymnasium.make`` are its spec keys plus
    ``cost``. Returns the ids (those already registered are left as they are)."""
    if registry is None:
        from arlkit.registry import get_registry

        registry = get_registry()
    ids = []
    for name in sorted(registry.components("environment")):
        if name in _SKIPPED:
            continue
        env_id = gym_id(name)
        ids.append(env_id)
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=functools.partial(make_env, name))
    return ids
