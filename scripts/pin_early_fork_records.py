#!/usr/bin/env python3
"""Pin result files made before Early Fork's rebuild (issue 21) to the build they used.

Until issue 21, ``early-fork`` meant the scaled build (every reward scaled by 1/N); now it
means the paper's reading and the old build is ``early-fork:...,rewards=scaled``. A record or
experiment file whose Early Fork spec names no ``rewards`` key was made with the old build:
this adds ``rewards=scaled`` to its spec (and ``rewards``/``chain_b`` to a record's resolved
``config.env``, as a run of the pinned spec would record them), so that reading or resuming
it means what it meant. Files already pinned are left as they are.

    python scripts/pin_early_fork_records.py docs/results          # pin every file under it
    python scripts/pin_early_fork_records.py --check docs/results  # exit 1 if one is unpinned

Only for files written before the rebuild: a record written afterwards without ``rewards=``
used the paper's build and must not be pinned (the records carry no date to tell them apart;
the spec files now name ``rewards=`` on every Early Fork row, so new records always say).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

_UNPINNED = re.compile(r"^early-fork(:(?!.*\brewards=)[^\"]*)?$")


def pin_spec(spec: str) -> str:
    """``spec`` with ``rewards=scaled`` added if it is an Early Fork spec without ``rewards=``."""
    if not isinstance(spec, str) or not _UNPINNED.match(spec):
        return spec
    return spec + (",rewards=scaled" if ":" in spec else ":rewards=scaled")


def unpinned(spec) -> bool:
    return isinstance(spec, str) and pin_spec(spec) != spec


def _pin_record(rec: dict) -> bool:
    if not unpinned(rec.get("env_spec")):
        return False
    rec["env_spec"] = pin_spec(rec["env_spec"])
    env = (rec.get("config") or {}).get("env")
    if isinstance(env, dict) and env.get("name") == "early-fork":
        env.setdefault("rewards", "scaled")
        env.setdefault("chain_b", 0.0)
    return True


def _pin_experiment(data: dict) -> bool:
    changed = False
    for group in (data.get("experiment") or {}).get("groups") or ():
        if unpinned(group.get("env")):
            group["env"] = pin_spec(group["env"])
            changed = True
    return changed


def pin_file(path: Path, write: bool) -> int:
    """The number of records (or experiment groups) in ``path`` that were unpinned."""
    if path.name == "experiment.json":
        data = json.loads(path.read_text())
        n = int(_pin_experiment(data))
        if n and write:
            path.write_text(json.dumps(data, indent=2) + "\n")
        return n
    lines, n = [], 0
    for line in path.read_text().splitlines():
        if not line.strip():
            lines.append(line)
            continue
        rec = json.loads(line)
        if _pin_record(rec):
            n += 1
            line = json.dumps(rec, sort_keys=True, allow_nan=False)  # as the result store writes it
        lines.append(line)
    if n and write:
        path.write_text("\n".join(lines) + "\n")
    return n


def files(root: Path):
    yield from sorted(root.rglob("*.jsonl"))
    yield from sorted(root.rglob("experiment.json"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("roots", nargs="+", type=Path)
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 if a file is unpinned")
    a = ap.parse_args(argv)
    total = 0
    for root in a.roots:
        for path in files(root):
            n = pin_file(path, write=not a.check)
            if n:
                total += n
                print(f"{path}: {n} {'unpinned' if a.check else 'pinned'}")
    return 1 if a.check and total else 0


if __name__ == "__main__":
    sys.exit(main())
