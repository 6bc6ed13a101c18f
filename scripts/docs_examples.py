#!/usr/bin/env python3
"""Docs that cannot go stale: run the commands of the marked examples in Markdown files and
check (or rewrite) the output shown under each.

    python scripts/docs_examples.py --check README.md docs/viewer.md     # exit 1 and a diff if stale
    python scripts/docs_examples.py --write README.md docs/viewer.md     # put today's output in
    python scripts/docs_examples.py --write --screenshots docs/viewer.md # also regenerate screenshots

An example is a fenced ``console`` block right after a marker comment::

    <!-- docs-example -->
    ```console
    $ arlkit run --env late-fork:n=4 --agent optimal --episodes 30
    env late-fork:n=4  agent optimal  seed 0
    return 30  (earned 30, 0 queries at c=0.5)  steps 150  wall 0.002s
    ```

Lines starting with ``$ `` are commands (a line ending in ``\\`` continues on the next, and
a command ending in ``<<'EOF'`` takes the lines up to ``EOF`` as its input);
the lines after a command, up to the next command, are what it prints (stdout and stderr
together, as a terminal shows them). Markers:

* ``<!-- docs-example -->``: checked by ``--check`` (and so by ``tests/test_docs.py``);
* ``<!-- docs-example: slow -->``: run only by ``--write`` and ``--check --slow``;
* ``<!-- docs-example: screenshot -->``: run only with ``--screenshots`` (they write the PNGs
  the docs show); their output is not compared.

All examples of one file run in order in one fresh working folder, in which ``docs`` and
``scripts`` point at the repository's (so ``docs/example_problem.toml`` resolves and a
screenshot lands in ``docs/``), so a later example can read a file an earlier one wrote.
``arlkit ...`` commands run in this process (``arlkit.cli.main``: no interpreter start-up per
command); any other command runs in ``bash`` with this interpreter's folder (the virtual
environment's ``bin``) first on ``PATH``. When comparing, numbers that measure time (``wall 0.123s``,
``"wall_s": 0.01``, ``12 s``) are masked: they differ on every run and say nothing about
the code.
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import io
import os
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MARKER = re.compile(r"^<!--\s*docs-example(?::\s*(?P<kind>[a-z-]+))?\s*-->\s*$")
HEREDOC = re.compile(r"<<-?\s*'?(\w+)'?\s*$")
FENCE_OPEN = "```console"
FENCE_CLOSE = "```"

#: Time measurements, masked when outputs are compared (patterns and what they become).
_TIMINGS = [
    (re.compile(r'("wall_s": )-?\d+(\.\d+)?(e-?\d+)?'), r"\1<t>"),
    (re.compile(r"\bwall \d+(\.\d+)?\s?s\b"), "wall <t>s"),
    (re.compile(r"\b\d+(\.\d+)? ?s\b(?!\w)"), "<t> s"),
    (re.compile(r"\b\d+(\.\d+)?ms\b"), "<t> ms"),
]


def normalize(text: str) -> str:
    """``text`` with its time measurements masked and trailing blanks dropped."""
    for pat, rep in _TIMINGS:
        text = pat.sub(rep, text)
    return "\n".join(line.rstrip() for line in text.strip("\n").splitlines())


class Example:
    """A marked ``console`` block: ``commands`` [(command, shown output)] and where it is."""

    def __init__(self, path: Path, kind: str, start: int, end: int, commands: list[tuple[str, str]]):
        self.path, self.kind, self.start, self.end, self.commands = path, kind, start, end, commands

    def render(self, outputs: list[str]) -> list[str]:
        lines = [FENCE_OPEN]
        for (cmd, _), out in zip(self.commands, outputs):
            first, *rest = cmd.split("\n")
            if HEREDOC.search(first):
                lines += ["$ " + first] + rest
            else:
                lines += ["$ " + first] + ["  " + r for r in rest]
            lines += [ln.rstrip() for ln in out.rstrip("\n").splitlines()] if out.strip() else []
        lines.append(FENCE_CLOSE)
        return lines


def parse(path: Path) -> tuple[list[str], list[Example]]:
    """The file's lines and its marked examples (``start``/``end``: the fence lines' indexes)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    examples = []
    i = 0
    while i < len(lines):
        m = MARKER.match(lines[i])
        if not m:
            i += 1
            continue
        kind = m.group("kind") or "check"
        if kind not in ("check", "slow", "screenshot"):
            raise SystemExit(f"{path}:{i + 1}: unknown marker kind {kind!r} (check, slow or screenshot)")
        j = i + 1
        if j >= len(lines) or lines[j].strip() != FENCE_OPEN:
            raise SystemExit(f"{path}:{i + 1}: a docs-example marker must be followed by a ```console block")
        k = j + 1
        commands: list[tuple[str, list[str]]] = []
        while k < len(lines) and lines[k].strip() != FENCE_CLOSE:
            line = lines[k]
            if line.startswith("$ "):
                cmd = line[2:]
                while cmd.endswith("\\") and k + 1 < len(lines):
                    k += 1
                    cmd = cmd + "\n" + lines[k].strip()
                heredoc = HEREDOC.search(cmd)
                if heredoc:  # the lines up to the closing word are the command's input
                    while k + 1 < len(lines):
                        k += 1
                        cmd = cmd + "\n" + lines[k]
                        if lines[k] == heredoc.group(1):
                            break
                commands.append((cmd, []))
            elif commands:
                commands[-1][1].append(line)
            elif line.strip():
                raise SystemExit(f"{path}:{k + 1}: output before the first '$ ' command")
            k += 1
        if k >= len(lines):
            raise SystemExit(f"{path}:{j + 1}: the ```console block is not closed")
        if not commands:
            raise SystemExit(f"{path}:{j + 1}: the example has no '$ ' command")
        examples.append(Example(path, kind, j, k, [(c, "\n".join(o)) for c, o in commands]))
        i = k + 1
    return lines, examples


def _run_arlkit(argv: list[str]) -> str:
    from arlkit.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        code = main(argv)
    return buf.getvalue() + (f"[exit {code}]\n" if code else "")


def run_command(cmd: str, cwd: Path) -> str:
    """What ``cmd`` prints in ``cwd`` (stdout and stderr together; a non-zero exit status is
    shown as a last line ``[exit N]``)."""
    flat = cmd.replace("\\\n", " ")
    simple = "\n" not in flat and not set(flat) & set("|><;&`$")
    words = shlex.split(flat) if simple else []
    simple = bool(words) and words[0] == "arlkit"
    if simple:
        old = os.getcwd()
        os.chdir(cwd)
        try:
            return _run_arlkit(words[1:])
        finally:
            os.chdir(old)
    env = dict(os.environ)
    # The interpreter's own folder first: in a virtual environment it holds ``python`` and
    # ``arlkit`` (a symlink elsewhere would not find the environment's packages).
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    p = subprocess.run(["bash", "-c", flat], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True, timeout=1800)
    return p.stdout + (f"[exit {p.returncode}]\n" if p.returncode else "")


def process(path: Path, *, write: bool, slow: bool, screenshots: bool, log=print) -> list[str]:
    """Run ``path``'s examples; rewrite it (``write``) or return the differences found."""
    lines, examples = parse(path)
    problems: list[str] = []
    rendered: list[tuple[Example, list[str]]] = []
    with tempfile.TemporaryDirectory(prefix="arlkit-docs-") as tmp:
        cwd = Path(tmp)
        for name in ("docs", "scripts"):
            (cwd / name).symlink_to(ROOT / name)
        for ex in examples:
            wanted = ex.kind == "check" or (ex.kind == "slow" and (write or slow)) or (
                ex.kind == "screenshot" and screenshots)
            if not wanted:
                continue
            outputs = []
            for cmd, shown in ex.commands:
                log(f"{path}:{ex.start + 1}: $ {cmd.splitlines()[0]}")
                got = run_command(cmd, cwd)
                outputs.append(got if ex.kind != "screenshot" else shown)
                if ex.kind != "screenshot" and normalize(got) != normalize(shown):
                    diff = difflib.unified_diff(normalize(shown).splitlines(), normalize(got).splitlines(),
                                                "in the docs", "printed now", lineterm="")
                    problems.append(f"{path}:{ex.start + 1}: `{cmd.splitlines()[0]}` prints something else now:\n"
                                    + "\n".join(diff))
            rendered.append((ex, ex.render(outputs)))
    if write:
        for ex, block in reversed(rendered):  # from the end, so earlier blocks keep their line numbers
            lines[ex.start:ex.end + 1] = block
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return problems


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+", type=Path, help="Markdown files with docs-example blocks")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="compare and report differences (exit 1 if any)")
    mode.add_argument("--write", action="store_true", help="rewrite the outputs in the files")
    ap.add_argument("--slow", action="store_true", help="with --check: also the examples marked slow")
    ap.add_argument("--screenshots", action="store_true", help="also run the screenshot examples")
    ap.add_argument("--quiet", action="store_true", help="do not list the commands as they run")
    args = ap.parse_args(argv)
    log = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr, flush=True))
    problems = []
    for path in args.files:
        if not path.is_file():
            print(f"docs_examples: no such file: {path}", file=sys.stderr)
            return 2
        problems += process(path, write=args.write, slow=args.slow, screenshots=args.screenshots, log=log)
    if args.check and problems:
        print("\n\n".join(problems))
        print(f"\n{len(problems)} example(s) out of date: run python scripts/docs_examples.py --write "
              + " ".join(map(str, args.files)))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
