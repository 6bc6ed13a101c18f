"""Search trees as data: a step's whole tree saved to disk and loaded back bit for bit.

A saved tree is two files side by side, ``step-000012.npz`` and ``step-000012.json``:

* the ``.npz`` (compressed) holds the flat :class:`~arlkit.search.tree.TreeArrays` trimmed to
  the tree's ``num_nodes`` (the storage past it is unused), one array per field, with the
  dtypes the kernels use;
* the ``.json`` header says what the tree is: ``format`` (``arlkit-tree``), ``version``, the
  run's ``env`` and ``agent`` specs and ``seed``, the real ``step`` and ``state``, the
  ``decision`` taken from it, ``regular_rl``, the planner's ``decision_rule`` and ``lcb_z``,
  ``sims``, ``num_nodes``, ``num_actions``, ``max_nodes``, and
  ``arrays`` (each field's dtype and shape), so another tool can read the ``.npz`` without arlkit.

``arlkit run ... --save-tree DIR`` writes one pair per real step (:class:`TreeSaver`, an
observer); :func:`load_tree` reads one back as a :class:`~arlkit.search.tree.SearchTree`
(``.arrays`` equal to the saved tree's, bit for bit; ``.to_networkx()`` for graph tools);
:func:`saved_trees` lists a folder's. The viewer logs a saved tree to Rerun with every node
(``arlkit view-tree``); nothing here needs it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from arlkit.errors import ArlkitError
from arlkit.observers import Observer
from arlkit.search.tree import EDGE_FIELDS, NODE_FIELDS, SearchTree, TreeArrays

__all__ = ["SavedTree", "save_tree", "load_tree", "saved_trees", "TreeSaver", "FORMAT", "VERSION"]

FORMAT = "arlkit-tree"
VERSION = 1
_FIELDS = {**NODE_FIELDS, **EDGE_FIELDS}


class SavedTree(NamedTuple):
    """A tree read back: ``tree`` (a :class:`SearchTree`) and its JSON ``header``."""

    tree: SearchTree
    header: dict[str, Any]


def _stem(folder: Path, step: int) -> Path:
    return folder / f"step-{int(step):06d}"


def save_tree(stem: str | os.PathLike, tree: SearchTree, header: dict[str, Any] | None = None) -> tuple[Path, Path]:
    """Write ``tree`` as ``STEM.npz`` (its arrays up to ``num_nodes``) and ``STEM.json``
    (``header`` plus the tree's sizes and array layout); each file is written under a
    temporary name and renamed into place. Returns the two paths."""
    stem = Path(stem)
    n = tree.num_nodes
    arrays = {name: np.ascontiguousarray(getattr(tree.arrays, name)[:n]) for name in _FIELDS}
    head = {"format": FORMAT, "version": VERSION, **(header or {}), "num_nodes": n,
            "num_actions": tree.num_actions, "max_nodes": tree.max_nodes,
            "arrays": {name: {"dtype": a.dtype.str, "shape": list(a.shape)} for name, a in arrays.items()}}
    npz, js = stem.with_suffix(".npz"), stem.with_suffix(".json")
    tmp_npz, tmp_js = stem.with_name(stem.name + ".tmp.npz"), stem.with_name(stem.name + ".tmp.json")
    with open(tmp_npz, "wb") as f:
        np.savez_compressed(f, **arrays)
    tmp_js.write_text(json.dumps(head, indent=1) + "\n")
    os.replace(tmp_npz, npz)
    os.replace(tmp_js, js)
    return npz, js


def load_tree(path: str | os.PathLike) -> SavedTree:
    """Read a saved tree (``STEM.npz``, ``STEM.json`` or ``STEM``): its arrays as they were
    saved (the same dtypes and values, bit for bit) and its header; a file that is not a
    saved tree, or whose arrays do not match its header, is one :class:`ArlkitError` line."""
    p = Path(path)
    stem = p.with_suffix("") if p.suffix in (".npz", ".json") else p
    npz, js = stem.with_suffix(".npz"), stem.with_suffix(".json")
    for f in (npz, js):
        if not f.is_file():
            raise ArlkitError(f"{f}: no such file (a saved tree is STEM.npz with its header STEM.json)")
    try:
        header = json.loads(js.read_text())
    except (ValueError, UnicodeDecodeError) as err:
        raise ArlkitError(f"{js}: not a saved tree's header (not JSON: {err})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ArlkitError(f"{js}: not a saved tree's header (format is not {FORMAT!r})")
    if header.get("version") != VERSION:
        raise ArlkitError(f"{js}: saved tree format version {header.get('version')!r}; this arlkit reads {VERSION}")
    n, A = int(header["num_nodes"]), int(header["num_actions"])
    try:
        with np.load(npz, allow_pickle=False) as data:
            loaded = {name: data[name] for name in _FIELDS}
    except (OSError, ValueError, KeyError) as err:
        raise ArlkitError(f"{npz}: not a saved tree's arrays ({err})") from None
    for name, dtype in _FIELDS.items():
        want = (n,) if name in NODE_FIELDS else (n, 2, A)
        a = loaded[name]
        if a.dtype != np.dtype(dtype) or a.shape != want:
            raise ArlkitError(f"{npz}: {name} is {a.dtype}{list(a.shape)}, the header says "
                              f"{np.dtype(dtype)}{list(want)}")
    tree = SearchTree.__new__(SearchTree)
    tree.num_actions = A
    tree.max_nodes = int(header.get("max_nodes", max(n, 2)))
    tree.arrays = TreeArrays(**loaded, num_nodes=np.array([n], dtype=np.int64))
    return SavedTree(tree, header)


def saved_trees(folder: str | os.PathLike) -> list[Path]:
    """The ``.npz`` files of the saved trees in ``folder``, by step."""
    return sorted(p for p in Path(folder).glob("step-*.npz") if not p.name.endswith(".tmp.npz"))


class TreeSaver(Observer):
    """Saves every real step's search tree into ``folder`` (``step-NNNNNN.npz`` and ``.json``).

    ``header`` (the run's ``env``, ``agent``, ``seed``) goes into every step's header. The
    folder is created; one that already holds saved trees is refused, so that two runs' trees
    are never mixed."""

    def __init__(self, folder: str | os.PathLike, header: dict[str, Any] | None = None):
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise ArlkitError(f"--save-tree {str(self.folder)!r} is a file, not a folder")
        if self.folder.is_dir() and saved_trees(self.folder):
            raise ArlkitError(f"--save-tree {str(self.folder)!r} already holds saved trees; give a new or empty "
                              "folder (a run's trees are not mixed with another's)")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.header = dict(header or {})
        self.saved: list[Path] = []
        self.steps_without_tree = 0

    def on_run_start(self, info):
        # What reading the tree needs beside its arrays: regular RL has no query edges to
        # choose, and the planner's decision rule says which edge it takes at each node.
        task, config = info.get("task"), info.get("agent_config")
        self.header.setdefault("regular_rl", bool(getattr(task, "regular_rl", False)))
        self.header.setdefault("decision_rule", str(getattr(config, "decision", "max-q")))
        self.header.setdefault("lcb_z", float(getattr(config, "lcb_z", 1.0)))

    def on_decision(self, t, state, decision, info):
        tree = info.get("tree")
        if tree is None:
            self.steps_without_tree += 1
            return
        head = {**self.header, "step": int(t), "state": int(state),
                "decision": {"query": bool(decision[0]), "action": int(decision[1])},
                "sims": int(info.get("sims", 0) or 0), "stopped_early": bool(info.get("stopped_early", False))}
        npz, _ = save_tree(_stem(self.folder, t), tree, head)
        self.saved.append(npz)
