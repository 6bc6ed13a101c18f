"""An arlkit problem as a ``gymnasium.Env``, and every arlkit environment as a Gymnasium id.

By default one Gymnasium episode is one arlkit **run**: the problem's whole horizon, all its
episodes (an ARL agent's value of a query depends on how many episodes are left, so the run
is the task). It starts in ``start_state``; after the last step of each of the problem's
episodes the state is reset to ``start_state`` (``info["episode_end"]`` says so), and after
the horizon the Gymnasium episode is truncated (a time limit, not a terminal state). With
``episode_per_reset=True`` one Gymnasium episode is one of the problem's episodes instead
(``terminated`` at its end, as tools such as ``RecordEpisodeStatistics`` expect): the run
goes on across resets, and the reset after its last step starts a new run. Either way
``gymnasium.make`` sets ``env.spec.max_episode_steps``. Each step takes ``action = (query, a)``
(a regular-RL problem, where every reward is observed, takes ``a`` alone):

* ``reward``: the observed reward minus the query cost ``c`` if ``query == 1``, else 0 (the
  agent sees nothing and pays nothing); in a regular-RL problem every reward is observed and
  free, so ``reward`` is the reward;
* ``info``: ``reward`` (the reward earned, observed or not: for evaluation only),
  ``queried``, ``cost`` (what this step paid), ``action`` (the action taken),
  ``action_mask`` (int8 ``[A]``: the actions of the next state), ``episode_end`` (this step
  ended one of the problem's episodes) and ``t`` (the steps taken in the run); a reset's
  ``info`` has ``new_run`` (a run starts here) and ``t``.

States with fewer actions than ``A`` take an action they lack as ``a mod num_actions[s]``
(an action space cannot depend on the state; ``info["action"]`` says which was taken).
``render_mode="ansi"`` renders the step as text (:meth:`ARLEnv.render`). An arlkit agent
plays in a Gymnasium loop through :class:`arlkit.gym.Policy`.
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

    Spaces: ``observation_space = Discrete(S)``; ``action_space = MultiDiscrete([2, A])``, or
    ``Discrete(A)`` for a regular-RL problem (every reward is observed: no query bit).
    ``problem`` is the wrapped problem; ``spec_text`` the arlkit spec that built it;
    ``max_episode_steps`` the length of one Gymnasium episode (the horizon, or with
    ``episode_per_reset`` one of the problem's episodes), which ``gymnasium.make`` puts in
    ``env.spec.max_episode_steps``. ``render_mode="ansi"``: :meth:`render` returns a text
    picture of the step.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, problem: ARLProblem, spec_text: str = "", render_mode: str | None = None,
                 episode_per_reset: bool = False):
        if render_mode not in (None, "ansi"):
            raise ConfigError(f"ARLEnv renders text only; render_mode must be None or 'ansi', got {render_mode!r}")
        if not isinstance(episode_per_reset, (bool, np.bool_)):
            raise ConfigError(f"episode_per_reset must be true or false, got {episode_per_reset!r}")
        if episode_per_reset and problem.episode_length is None:
            raise ConfigError(f"{spec_text or problem.name} is one continuing episode: episode_per_reset needs a task "
                              "with episodes")
        self.problem = problem
        self.spec_text = spec_text or problem.name
        self.render_mode = render_mode
        self.episode_per_reset = bool(episode_per_reset)
        S, A = problem.num_states, problem.max_actions
        self.regular_rl = bool(problem.regular_rl)
        self.observation_space = spaces.Discrete(S)
        self.action_space = spaces.Discrete(A) if self.regular_rl else spaces.MultiDiscrete([2, A])
        self.max_episode_steps = int(problem.steps_per_episode if self.episode_per_reset else problem.horizon)
        self._num_actions = problem.num_actions.astype(np.int64)
        self._cost = 0.0 if problem.regular_rl else float(problem.query_cost)
        self._t = 0
        self._state = int(problem.start_state)
        self._run_started = False
        self._return = 0.0
        self._last: dict[str, Any] | None = None
        # What the queries bought so far, per pair: the sufficient statistic of a belief.
        self._seen = np.zeros((S, A), dtype=np.int64)
        self._seen_sum = np.zeros((S, A))

    def _mask(self, state: int) -> np.ndarray:
        return (np.arange(self.problem.max_actions) < self._num_actions[state]).astype(np.int8)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[int, dict[str, Any]]:
        """Start a run, or with ``episode_per_reset`` the next of the run's episodes: a new run
        starts at the first reset, after the run's last step, when ``seed`` is given and when
        ``options={"new_run": True}``. ``info["new_run"]`` says which; ``info["t"]`` is the step
        of the run."""
        super().reset(seed=seed)
        new_run = (not self.episode_per_reset or not self._run_started or self._t >= self.problem.horizon
                   or seed is not None or bool((options or {}).get("new_run", False)))
        if new_run:
            self._t = 0
            self._state = int(self.problem.start_state)
            self._return = 0.0
            self._seen[:] = 0
            self._seen_sum[:] = 0.0
            self._run_started = True
        self._last = None
        return self._state, {"action_mask": self._mask(self._state), "episode_end": False, "t": self._t,
                             "new_run": bool(new_run)}

    def _parse(self, action) -> tuple[bool, int]:
        flat = np.asarray(action).ravel()
        if self.regular_rl:
            if flat.shape != (1,) or not self.action_space.contains(np.int64(flat[0])):
                raise ConfigError(f"{self.spec_text}: a regular-RL task's action is an action in "
                                  f"0..{self.problem.max_actions - 1} (no query bit), got {action!r}")
            return False, int(flat[0])
        if flat.shape != (2,) or not self.action_space.contains(flat.astype(np.int64)):
            raise ConfigError(f"{self.spec_text}: an action is (query in 0..1, action in "
                              f"0..{self.problem.max_actions - 1}), got {action!r}")
        return bool(flat[0]), int(flat[1])

    def step(self, action) -> tuple[int, float, bool, bool, dict[str, Any]]:
        if self._t >= self.problem.horizon:
            raise ConfigError(f"{self.spec_text}: the run is over ({self.problem.horizon} steps); call reset()")
        query, a = self._parse(action)
        state = self._state
        taken = a % int(self._num_actions[state])
        out = self.problem.step(self._t, state, query, taken, self.np_random)
        queried = query and not self.regular_rl
        if self.regular_rl:
            reward = float(out.reward)
        elif queried:
            reward = float(out.observed_reward) - self._cost
        else:
            reward = 0.0
        if out.observed_reward is not None:
            self._seen[state, taken] += 1
            self._seen_sum[state, taken] += float(out.observed_reward)
        self._t += 1
        self._return += float(out.reward) - (self._cost if queried else 0.0)
        self._state = int(out.next_state)
        if self.episode_per_reset:  # an episode of the problem is over: nothing more to earn in it
            terminated, truncated = bool(out.episode_end), False
        else:
            terminated, truncated = False, self._t >= self.problem.horizon
        info = {"reward": float(out.reward), "queried": queried, "cost": self._cost if queried else 0.0,
                "action": taken, "action_mask": self._mask(self._state), "episode_end": bool(out.episode_end),
                "t": self._t}
        self._last = {"state": state, "query": queried, "action": taken, "reward": float(out.reward)}
        return self._state, reward, terminated, truncated, info

    def render(self) -> str | None:
        """With ``render_mode="ansi"``: the run's step, the state, the last decision and its
        reward (seen or not), the return so far, and what the queries have shown of each pair
        (the observed rewards: a belief's sufficient statistic)."""
        if self.render_mode is None:
            return None
        p = self.problem
        L = p.steps_per_episode
        episodes = -(-p.horizon // L)
        lines = [f"{self.spec_text}  t={self._t}/{p.horizon}  episode {min(self._t // L + 1, episodes)}/"
                 f"{episodes}  state {self._state}  return {self._return:.4g}"]
        if self._last is None:
            lines.append("  (no step yet)")
        else:
            last = self._last
            if self.regular_rl:
                lines.append(f"  last: s={last['state']} a={last['action']} -> reward {last['reward']:.4g}")
            elif last["query"]:
                lines.append(f"  last: s={last['state']} query, a={last['action']} -> reward {last['reward']:.4g} "
                             f"seen (paid {self._cost:g})")
            else:
                lines.append(f"  last: s={last['state']} no query, a={last['action']} -> reward not seen")
        pairs = np.argwhere(self._seen > 0)
        if pairs.size:
            shown_pairs = [f"s{s} a{a}: {self._seen[s, a]} seen, mean {self._seen_sum[s, a] / self._seen[s, a]:.3g}"
                           for s, a in pairs[:12]]
            more = f"  (+{len(pairs) - 12} more pairs)" if len(pairs) > 12 else ""
            lines.append("  observed rewards: " + "; ".join(shown_pairs) + more)
        else:
            lines.append("  observed rewards: none yet")
        return "\n".join(lines) + "\n"


def gym_id(name: str) -> str:
    """The Gymnasium id of the arlkit environment ``name``: ``late-fork`` -> ``arlkit/LateFork-v0``."""
    parts = [_ACRONYMS.get(p, p[:1].upper() + p[1:]) for p in name.replace("_", "-").split("-") if p]
    return f"arlkit/{''.join(parts)}-v0"


def make_env(arlkit_name: str, cost: float | None = None, render_mode: str | None = None,
             episode_per_reset: bool = False, **keys) -> gymnasium.Env:
    """The entry point of every ``arlkit/...`` id: the environment ``arlkit_name`` built from
    the spec keys ``keys`` (Python values, checked as spec values are), with query cost
    ``cost`` (``None``: the environment's), inside a ``TimeLimit`` of its
    ``max_episode_steps`` (so that ``env.spec.max_episode_steps`` is set: the length depends
    on the keys, which a registration cannot know)."""
    from arlkit.registry import get_registry
    from arlkit.spec import config_from_values, format_spec

    comp = get_registry().get("environment", arlkit_name)
    config = config_from_values(comp.config, keys, owner=arlkit_name)
    problem = config.build()
    if cost is not None:
        problem = problem.with_horizon(query_cost=cost)
    env = ARLEnv(problem, spec_text=format_spec(arlkit_name, config), render_mode=render_mode,
                 episode_per_reset=episode_per_reset)
    return gymnasium.wrappers.TimeLimit(env, env.max_episode_steps)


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
