"""Provenance: which code produced a results folder.

``experiment.json`` records :func:`current_provenance`: the arlkit version, the git commit
of the arlkit source tree when it is a git checkout (whether the tree had uncommitted
changes, a hash of them, and a hash of the code alone: ``arlkit``, ``plugins``, ``viewer``
and ``pyproject.toml`` as they are in the working tree, so that a commit that changes only
docs, tests or results does not count as a code change), every plugin distribution that was loaded with its version,
and the Python, numpy and numba versions. Resuming a folder whose records came from other
code would mix results of two programs in one table, so :func:`code_change` names the first
difference and ``arlkit reproduce`` refuses to resume unless told ``--allow-code-change``
(or ``--fresh``).
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

__all__ = ["current_provenance", "code_change", "git_state"]


def _git(args: list[str], cwd: Path) -> bytes | None:
    try:
        done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, timeout=10,
                              env={**os.environ, "GIT_OPTIONAL_LOCKS": "0", "LC_ALL": "C"})
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


@functools.lru_cache(maxsize=None)
def git_state(package_dir: str) -> dict | None:
    """``{"commit", "dirty", "diff_sha256"}`` of the git checkout that holds ``package_dir``,
    or None when it is not a tracked part of one (an installed wheel, no git)."""
    here = Path(package_dir)
    if _git(["ls-files", "--error-unmatch", "__init__.py"], here) is None:
        return None  # not tracked: e.g. site-packages inside somebody else's repository
    head = _git(["rev-parse", "HEAD"], here)
    status = _git(["status", "--porcelain", "--untracked-files=no"], here)
    if head is None or status is None:
        return None
    state = {"commit": head.decode().strip(), "dirty": bool(status.strip()), "diff_sha256": None}
    if state["dirty"]:
        diff = _git(["diff", "HEAD", "--no-ext-diff", "--binary"], here)
        state["diff_sha256"] = hashlib.sha256(diff or b"").hexdigest()
    state["code_sha256"] = _code_hash(here)
    return state


#: What runs, relative to the checkout's root: a commit or an uncommitted edit that touches
#: none of these (the README, docs, results, tests) is not a code change.
CODE_PATHS = ("arlkit", "plugins", "viewer", "pyproject.toml")


def _code_hash(here: Path) -> str | None:
    """A hash of the tracked code files as they are in the working tree: the blob ids at HEAD
    plus the uncommitted diff, both restricted to :data:`CODE_PATHS`."""
    top = _git(["rev-parse", "--show-toplevel"], here)
    if top is None:
        return None
    root = Path(top.decode().strip())
    tree = _git(["ls-tree", "-r", "HEAD", "--", *CODE_PATHS], root)
    diff = _git(["diff", "HEAD", "--no-ext-diff", "--binary", "--", *CODE_PATHS], root)
    if tree is None or diff is None:
        return None
    return hashlib.sha256(tree + b"\0" + diff).hexdigest()


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def current_provenance(registry=None) -> dict:
    """What code this process runs (see the module docstring). ``registry`` defaults to
    the process-wide one; its loaded plugins are listed by distribution."""
    import numba
    import numpy

    import arlkit

    if registry is None:
        from arlkit.registry import get_registry

        registry = get_registry()
    plugins: dict[str, dict] = {}
    for name, dist in registry.plugins:
        entry = plugins.setdefault(dist or f"(entry point {name})",
                                   {"version": _version(dist) if dist else None, "entry_points": []})
        entry["entry_points"].append(name)
    for entry in plugins.values():
        entry["entry_points"].sort()
    return {
        "arlkit": _version("arlkit") or arlkit.__version__,
        "git": git_state(str(Path(arlkit.__file__).resolve().parent)),
        "plugins": dict(sorted(plugins.items())),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
    }


def _describe_git(g) -> str:
    if not g:
        return "no git checkout"
    text = f"commit {g.get('commit', '?')[:12]}"
    if g.get("dirty"):
        text += f" with uncommitted changes {str(g.get('diff_sha256') or '')[:12]}"
    return text


def code_change(recorded, now: dict) -> str | None:
    """The first way ``now`` differs from the ``recorded`` provenance, as a phrase
    (None when they agree). A missing or malformed record counts as different."""
    if not isinstance(recorded, dict):
        return "the folder's experiment.json records no provenance (written by an older arlkit, or edited)"
    for field in ("arlkit", "python", "numpy", "numba"):
        if recorded.get(field) != now.get(field):
            return f"{field} {recorded.get(field)} then, {now.get(field)} now"
    then_git, now_git = recorded.get("git"), now.get("git")
    if isinstance(then_git, dict) and isinstance(now_git, dict) and then_git.get("code_sha256") \
            and now_git.get("code_sha256"):
        if then_git["code_sha256"] != now_git["code_sha256"]:  # only the code counts, not docs or results
            return (f"{_describe_git(then_git)} then, {_describe_git(now_git)} now "
                    f"(the code under {', '.join(CODE_PATHS)} differs)")
    elif then_git != now_git:  # recorded before code hashes: any commit or edit counts
        return f"{_describe_git(then_git)} then, {_describe_git(now_git)} now"
    old = {d: (e or {}).get("version") for d, e in (recorded.get("plugins") or {}).items()} \
        if isinstance(recorded.get("plugins"), dict) else {}
    new = {d: e["version"] for d, e in now["plugins"].items()}
    for dist in sorted(set(old) | set(new)):
        if old.get(dist, "absent") != new.get(dist, "absent"):
            return (f"plugin {dist} {old.get(dist, 'absent') or '(no version)'} then, "
                    f"{new.get(dist, 'absent') or '(no version)'} now")
    return None
