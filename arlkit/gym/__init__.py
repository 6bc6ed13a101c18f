"""arlkit and Gymnasium, both ways (the optional extra ``arlkit[gym]``).

* :class:`ARLEnv`: an arlkit problem as a ``gymnasium.Env``: action ``MultiDiscrete([2, A])``
  (query flag, action), observation the state, reward the observed reward minus the query
  cost when queried and 0 when not, ``info["reward"]`` the reward earned either way. Every
  registered arlkit environment is a Gymnasium id, ``arlkit/LateFork-v0`` and so on, whose
  keyword arguments are the spec keys (:func:`register_envs`, run when this package is
  imported; ``gymnasium.make("arlkit.gym:arlkit/LateFork-v0", n=4)`` imports it first).
* :class:`Policy`: an arlkit agent in a Gymnasium loop (``reset(seed)``, ``act(obs)``,
  ``observe(obs, reward, terminated, truncated, info)``).
* :class:`ActiveRewardWrapper`: any Gymnasium environment made active in the same way.
* :func:`problem_from_gym`: a discrete Gymnasium environment that exposes its model
  (``unwrapped.P``: FrozenLake, CliffWalking, Taxi) as a tabular :class:`~arlkit.ARLProblem`;
  the ``gym`` environment component (``--env gym:id=FrozenLake-v1``) builds it.

The core (``arlkit``) never imports this package, so arlkit works without Gymnasium.
"""

from __future__ import annotations

try:
    import gymnasium  # noqa: F401
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise ImportError("arlkit.gym needs Gymnasium, the optional extra: pip install 'arlkit[gym]'") from err

from arlkit.gym.env import ARLEnv, gym_id, register_envs
from arlkit.gym.tabular import problem_from_gym
from arlkit.gym.policy import Policy
from arlkit.gym.wrapper import ActiveRewardWrapper

__all__ = ["ARLEnv", "ActiveRewardWrapper", "Policy", "problem_from_gym", "register_envs", "gym_id"]

register_envs()
