"""What input may make arlkit import: only the modules it asked for.

Gymnasium imports the module named before a colon in an environment id
(``gymnasium.make("pkg.mod:Name-v0")`` runs ``import pkg.mod``), so a spec such as
``--env gym:id=pkg.mod:Name-v0``, or one inside an experiment file, would run any module on
the path, already on ``reproduce --dry-run``. :func:`check_gym_id` refuses such an id unless
the module is arlkit's own (``arlkit.gym``) or the user opts in with the environment
variable :data:`ALLOW_GYM_MODULES` (``ARLKIT_ALLOW_GYM_MODULES=1``); docs/gym.md says so.
"""

from __future__ import annotations

import os

from arlkit.errors import ConfigError

__all__ = ["ALLOW_GYM_MODULES", "check_gym_id"]

#: Set to ``1`` to let a Gymnasium id name a module to import (``pkg.mod:Name-v0``).
ALLOW_GYM_MODULES = "ARLKIT_ALLOW_GYM_MODULES"

#: Modules an id may name without the opt-in: arlkit's own, which registers ``arlkit/...``.
_OWN_MODULES = ("arlkit.gym",)


def check_gym_id(env_id: str, owner: str = "gym") -> None:
    """Refuse (one line) a Gymnasium id that names a module to import, unless allowed."""
    module, colon, _ = str(env_id).partition(":")
    if not colon or module in _OWN_MODULES or os.environ.get(ALLOW_GYM_MODULES) == "1":
        return
    raise ConfigError(f"{owner}: the id {env_id!r} names a module for Gymnasium to import ({module!r}); arlkit "
                      f"imports no module an input names: register the environment in a plugin, or set "
                      f"{ALLOW_GYM_MODULES}=1 to allow it")
