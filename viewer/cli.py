"""``arlkit view FILE.rrd [--web]``: open a recording in the Rerun viewer (``--log``: print its
decision log instead).

The viewer is the ``rerun`` binary that ships in the rerun-sdk wheel (package
``rerun_cli``; ``RERUN_CLI_PATH`` overrides it, as ``python -m rerun_cli`` honours it).
``--web`` serves the web viewer and the recording on localhost instead, for a machine
without a display: open the printed address in a browser (through an SSH tunnel if remote).
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path


from arlkit.cli.common import bounded
from arlkit.errors import ArlkitError, ConfigError
from arlkit.inputs import open_input

__all__ = ["rerun_binary", "view_command", "check_recording", "print_log", "add_view", "cmd_view", "web_address"]

RRD_MAGIC = b"RRF2"


def rerun_binary() -> str:
    """Path of the Rerun viewer binary bundled with rerun-sdk."""
    override = os.environ.get("RERUN_CLI_PATH")
    if override:
        if not os.path.exists(override):
            raise ArlkitError(f"RERUN_CLI_PATH={override!r} does not exist")
        return override
    try:
        import rerun_cli
    except ModuleNotFoundError:
        raise ArlkitError("the Rerun viewer is not installed (pip install 'rerun-sdk==0.41.*')") from None
    base = Path(rerun_cli.__file__).parent
    candidates = [base / "rerun"]
    if sys.platform == "darwin":
        candidates.insert(0, base / "Rerun.app" / "Contents" / "MacOS" / "Rerun")
    if sys.platform.startswith("win"):
        candidates = [base / "rerun.exe"]
    for c in candidates:
        if c.exists():
            return str(c)
    raise ArlkitError(f"the Rerun viewer binary is missing from {base} (reinstall rerun-sdk)")


def check_recording(path: str) -> Path:
    p = Path(path)
    if not p.exists():
        raise ArlkitError(f"no such recording: {path}")
    if p.is_dir():
        raise ArlkitError(f"{path} is a directory, not a .rrd recording")
    try:
        with open_input(p, "recording") as fh:  # a FIFO is refused, never waited on
            magic = fh.read(4)
    except ConfigError as err:
        raise ArlkitError(str(err)) from None
    except OSError as err:
        raise ArlkitError(f"cannot read {path}: {err.strerror or err}") from None
    if magic != RRD_MAGIC:
        raise ArlkitError(f"{path} is not a Rerun recording (.rrd): it does not start with {RRD_MAGIC!r}")
    return p


def view_command(path: str, *, web: bool = False, port: int = 9090, grpc_port: int = 9876,
                 bind: str = "127.0.0.1", blueprint: str | None = None) -> list[str]:
    """The viewer command line for ``path`` (native window, or web viewer on ``bind:port``),
    with ``blueprint`` (an ``.rbl`` file) as the layout instead of the recording's own."""
    cmd = [rerun_binary()]
    if web:
        cmd += ["--serve-web", "--bind", bind, "--web-viewer-port", str(port), "--port", str(grpc_port)]
    cmd.append(str(path))
    if blueprint:
        cmd.append(str(blueprint))
    return cmd


def _add_view(p):
    p.add_argument("file", metavar="FILE.rrd", help="a recording written by arlkit run --record")
    p.add_argument("--web", action="store_true",
                   help="serve the web viewer on localhost instead of opening a window (no display needed)")
    p.add_argument("--port", type=bounded(int, ge=0, le=65535), default=9090, help="with --web: HTTP port (default 9090)")
    p.add_argument("--grpc-port", type=bounded(int, ge=0, le=65535), default=9876,
                   help="with --web: port of the gRPC server the page reads the recording from (default 9876)")
    p.add_argument("--bind", default="127.0.0.1", help="with --web: address to listen on (default 127.0.0.1)")
    p.add_argument("--blueprint", metavar="FILE.rbl", help="a layout (.rbl) to use instead of the recording's own")
    p.add_argument("--log", action="store_true",
                   help="print the recording's decision log (why each step did or did not query) instead of "
                        "opening a viewer")
    p.add_argument("--steps", type=_steps, default=None, metavar="A-B|T|LIST",
                   help="with --log: only these real steps (e.g. 7-9, 7 or 3,7)")
    p.add_argument("--print-command", action="store_true", help="print the viewer command instead of running it")


def _steps(text: str) -> set[int]:
    import argparse

    try:
        out: set[int] = set()
        for part in text.split(","):
            lo, _, hi = part.strip().partition("-")
            a, b = int(lo), int(hi) if hi else int(lo)
            if a < 0 or b < a or b - a > 10_000_000:
                raise ValueError
            out.update(range(a, b + 1))
        return out
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be steps such as 7, 7-9 or 3,7, got {text!r}") from None


def print_log(path, steps: set[int] | None = None, out=None) -> int:
    """Print the decision log of a recording: per real step, each run's decision line and
    what a query would change (``arlkit compare`` recordings: every agent, labelled), after
    the notes (such as whether the exact answer was computed). Returns the lines printed."""
    from arlkit_viewer.readback import read_recording

    out = out or sys.stdout
    try:
        rows = read_recording(path)
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as err:  # Rerun's reader on a damaged file: RuntimeError, a decode error, ...
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        if "Failed to read RRD file at " in first:  # names the temporary copy, not the user's file
            first = first.split(": ", 1)[-1] if ": " in first else first
        raise ArlkitError(f"cannot read recording {str(path)!r}: it is damaged or truncated ({first[:200]})") from None
    logs = sorted((e for e in rows if e.endswith("/decisions")), key=lambda e: e[: -len("/decisions")])
    if not logs:
        raise ArlkitError(f"{path} has no decision log (it was not written by arlkit's recorder)")
    chosen = []  # per run: its label, notes and the decision lines at the steps asked for
    for ent in logs:
        prefix = ent[: -len("/decisions")].strip("/")
        label = f"[{prefix.rsplit('/', 1)[-1]}] " if prefix else ""
        notes = [r["TextLog:text"][0] for r in rows.get(f"{ent}/notes", [])]
        lines = [(r["step"], 1, r["TextLog:text"][0]) for r in rows[ent] if "step" in r]
        lines += [(r["step"], 0, r["TextLog:text"][0]) for r in rows.get(f"{ent}/if_queried", []) if "step" in r]
        picked = [text for t, _, text in sorted(lines, key=lambda x: (x[0], -x[1])) if steps is None or t in steps]
        chosen.append((label, notes, picked))
    if not any(picked for _, _, picked in chosen):
        return 0  # nothing at those steps: not even the notes, so the caller's one line is all
    printed = 0
    for label, notes, picked in chosen:
        for text in notes + picked:
            print(f"{label}{_printable(text)}", file=out)
            printed += 1
    return printed


def _printable(text: str) -> str:
    """``text`` with control characters (a terminal escape sequence in a problem's name, a line
    break) shown as escapes, so that a recording cannot drive the terminal."""
    return "".join(c if c.isprintable() or c == "\t" else repr(c)[1:-1] for c in str(text))


def web_address(bind: str, port: int) -> str:
    """The page's address, ``http://HOST:PORT`` (an IPv6 address in brackets, as URLs write it)."""
    host = f"[{bind}]" if ":" in bind and not bind.startswith("[") else bind
    return f"http://{host}:{port}"


def _check_web_address(bind: str, port: int, grpc_port: int) -> None:
    """Refuse, before "serving ..." is printed, an address the web viewer cannot serve or
    arlkit cannot print: port 0 (Rerun would pick one arlkit does not learn), a --bind that
    names no local address."""
    import ipaddress
    import socket

    for flag, value in (("--port", port), ("--grpc-port", grpc_port)):
        if value == 0:
            raise ArlkitError(f"{flag} 0 would let the viewer pick a port arlkit cannot show you: give a port "
                              f"1..65535 with --web")
    try:
        ipaddress.ip_address(bind)
    except ValueError:
        try:
            socket.getaddrinfo(bind, port, type=socket.SOCK_STREAM)
        except (OSError, UnicodeError):
            raise ArlkitError(f"--bind {bind!r} is neither an IP address nor a host name that resolves (e.g. 127.0.0.1, "
                              f"0.0.0.0, ::1)") from None


def _cmd_view(args) -> int:
    path = check_recording(args.file)
    if args.log:
        if not print_log(path, args.steps):
            raise ArlkitError(f"{args.file} has no decision at the steps asked for")
        return 0
    if args.blueprint is not None and not os.path.isfile(args.blueprint):
        raise ArlkitError(f"no such blueprint file: {args.blueprint}")
    if args.web:
        _check_web_address(args.bind, args.port, args.grpc_port)
    cmd = view_command(path, web=args.web, port=args.port, grpc_port=args.grpc_port, bind=args.bind,
                       blueprint=args.blueprint)
    if args.print_command:  # quoted: pasting it must run the viewer, not a path's shell syntax
        print(shlex.join(cmd))
        return 0
    if not args.web and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ArlkitError("no display (DISPLAY and WAYLAND_DISPLAY are unset): use arlkit view --web "
                          f"{args.file}, or run under xvfb-run")
    if args.web:
        print(f"serving {args.file} in the web viewer: open {web_address(args.bind, args.port)}"
              f"?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A{args.grpc_port}%2Fproxy  (Ctrl-C to stop)",
              file=sys.stderr, flush=True)
    sys.stdout.flush()
    try:
        if os.name == "posix":
            # Become the viewer: Ctrl-C and kill reach it directly, and no orphan is left.
            os.execv(cmd[0], cmd)
        return subprocess.call(cmd)
    except OSError as err:
        raise ArlkitError(f"cannot start the Rerun viewer {cmd[0]}: {err.strerror or err}") from None


add_view, cmd_view = _add_view, _cmd_view  # registered by the viewer plugin
