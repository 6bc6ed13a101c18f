"""The ``gym`` environment: a discrete Gymnasium environment's model as a tabular ARL problem.

``--env gym:id=FrozenLake-v1`` (also CliffWalking, with ``episode_length``, and Taxi) reads
``unwrapped.P`` through :func:`arlkit.gym.problem_from_gym`; docs/gym.md says what is exact.
This module imports Gymnasium only when the environment is built, so that the registry and
``arlkit plugins`` work without the optional extra.
"""

from __future__ import annotations

import attrs

from arlkit.errors import ConfigError
from arlkit.hookspecs import hookimpl
from arlkit.limits import MAX_PSEUDO_COUNT, MAX_STEPS
from arlkit.params import REQUIRED, param
from arlkit.registry import component
from arlkit.trust import check_gym_id

__all__ = ["GymConfig", "register_environments"]


def _make_kwargs(text: str) -> dict:
    """``key=value;key=value`` as keyword arguments for ``gymnasium.make`` (booleans, integers,
    numbers, else strings: ``is_slippery=false;map_name=8x8``)."""
    out = {}
    for pair in (p.strip() for p in text.split(";") if p.strip()):
        key, eq, raw = pair.partition("=")
        key, raw = key.strip(), raw.strip()
        if not eq or not key.isidentifier() or not raw:
            raise ConfigError(f"gym: make must be key=value pairs separated by ';' (make=is_slippery=false;"
                              f"map_name=8x8), got {pair!r}")
        low = raw.lower()
        if low in ("true", "false"):
            value = low == "true"
        else:
            try:
                value = int(raw)
            except ValueError:
                try:
                    value = float(raw)
                except ValueError:
                    value = raw
        out[key] = value
    return out


@component("environment", "gym")
@attrs.frozen
class GymConfig:
    """A discrete Gymnasium environment with a tabular model (unwrapped.P) as an ARL problem.

    Needs the optional extra: pip install 'arlkit[gym]'. Fields (defaults): id (required,
    e.g. FrozenLake-v1, CliffWalking-v1, Taxi-v4); make [none] (keyword arguments of
    gymnasium.make, key=value;key=value); episodes [30]; episode_length [auto: the
    environment's time limit]; transitions [known] or unknown; transition_alpha [auto: 1/S];
    rewards [unknown] or known.
    """

    id: str = param(REQUIRED, "the Gymnasium id, e.g. FrozenLake-v1, CliffWalking-v1, Taxi-v4", kind=str)
    make: str = param("", "keyword arguments for gymnasium.make, key=value separated by ';' (is_slippery=false;"
                          "map_name=8x8)", kind=str)
    episodes: int = param(30, "number of episodes", ge=1, le=MAX_STEPS)
    episode_length: int | None = param(None, "the environment's steps per episode (auto: its time limit, "
                                             "spec.max_episode_steps)", kind=int, ge=1, le=MAX_STEPS, optional=True)
    transitions: str = param("known", "whether the agent is told the transitions (known: unwrapped.P) or must "
                                      "learn them (unknown)", choices=("known", "unknown"))
    transition_alpha: float | None = param(None, "the agent's Dirichlet prior when transitions are unknown (auto: "
                                                 "1/S)", kind=float, gt=0.0, le=MAX_PSEUDO_COUNT, optional=True)
    rewards: str = param("unknown", "whether the agent is told the reward distributions", choices=("unknown", "known"))

    @id.validator
    def _no_module_prefix(self, attribute, value):  # before anything imports it, e.g. on --dry-run
        check_gym_id(value)

    def build(self):
        kwargs = _make_kwargs(self.make)
        try:
            from arlkit.gym.tabular import problem_from_gym
        except ImportError:
            raise ConfigError("gym: needs Gymnasium, the optional extra: pip install 'arlkit[gym]'") from None
        name = f"gym:id={self.id}" + (f",make={self.make}" if self.make else "")
        return problem_from_gym(self.id, episodes=self.episodes, episode_length=self.episode_length,
                                transitions_known=self.transitions == "known", transition_alpha=self.transition_alpha,
                                rewards_known=self.rewards == "known", make_kwargs=kwargs, name=name)


@hookimpl
def register_environments(register):
    register(GymConfig)
