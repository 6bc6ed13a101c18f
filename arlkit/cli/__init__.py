"""The ``arlkit`` command line: this entry point (:func:`main`), the helpers the command
modules share (:mod:`arlkit.cli.common`) and one module per command group (``run``,
``plugins``, ``bench``, ``demo``, ``evaluate``, the experiment commands); the viewer's
commands are in ``arlkit_viewer``. Each command is registered by a plugin through the
``register_commands`` hook, so this module names none of them. Bad input exits 2 with one line on stderr; Ctrl-C or SIGTERM
exits 130 with one line; stdout that cannot be written (closed, a full disk, a closed pipe)
exits 1, the same for every command and ``--help`` (one line, except for a closed pipe such
as ``| head``, which ends quietly)."""

from __future__ import annotations

import argparse
import errno
import gc
import os
import sys

from arlkit.cli.common import results_on_stdout_only
from arlkit.errors import ArlkitError, exception_line

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one readable line, exit 2, no usage dump
        raise _UsageError(f"{self.prog}: {message}")

    def _print_message(self, message, file=None):
        # argparse drops a failed write (--help > /dev/full would exit 0): let it reach main
        if message:
            (file or sys.stderr).write(message)


class _UsageError(Exception):
    pass


def build_parser(registry=None) -> argparse.ArgumentParser:
    """The parser of every subcommand the plugins register (``register_commands`` hook)."""
    from arlkit.registry import get_registry

    registry = registry or get_registry()
    parser = _Parser(prog="arlkit", description="Planning for Active Reinforcement Learning.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, command in registry.commands().items():
        try:  # on a scratch parser first: a plugin's broken command must not take the others down
            command.add_arguments(_Parser(prog=f"arlkit {name}"))
        except KeyboardInterrupt:
            raise
        except Exception as err:
            print(f"arlkit: command {name!r} (plugin {command.plugin!r}) failed to set up its arguments and was "
                  f"skipped: {exception_line(err)}", file=sys.stderr)
            continue
        p = sub.add_parser(name, help=command.help, description=command.help)
        p.set_defaults(_command=command)
        command.add_arguments(p)
    return parser


def _handle(command, args) -> int:
    """Run ``command``; a third-party handler's unexpected exception is one line naming it
    (a built-in's is a bug, and keeps its traceback)."""
    from arlkit.registry import BUILTIN_DISTRIBUTION, get_registry

    try:
        if getattr(args, "json", False) is True:
            with results_on_stdout_only():
                return command.handler(args) or 0
        return command.handler(args) or 0
    except (ArlkitError, KeyboardInterrupt, OSError, _UsageError):
        raise
    except Exception as err:
        dist = dict(get_registry().plugins).get(command.plugin)
        if dist == BUILTIN_DISTRIBUTION:
            raise
        raise ArlkitError(f"command {command.name!r} (plugin {command.plugin!r}) failed: {exception_line(err)}") from err


def _silence_stdout():
    """Point stdout at /dev/null, so that the interpreter's last flush at exit does not fail
    a second time (and print a traceback) on output that could not be written."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is no file (captured in a test): nothing to flush
        pass


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    """The ``arlkit`` command. SIGTERM (``kill``, a batch scheduler) stops every command as
    Ctrl-C does: "arlkit: interrupted", exit 130, child processes stopped."""
    import signal

    try:
        previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    except ValueError:  # not the main thread: leave signals alone
        previous = None
    try:
        return _main(argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _interrupted() -> int:
    # Interpreter shutdown would then walk numba's many objects (0.5 s or more on a busy
    # machine); frozen, they are skipped and Ctrl-C ends the command at once.
    gc.freeze()
    print("arlkit: interrupted", file=sys.stderr)
    return 130


def _caused_by_interrupt(err: BaseException) -> bool:
    seen = 0
    while err is not None and seen < 20:
        if isinstance(err, KeyboardInterrupt):
            return True
        err = err.__cause__ or err.__context__
        seen += 1
    return False


def _stdout_closed() -> bool:
    """Whether there is no stdout to print to (``arlkit ... >&-``)."""
    if sys.stdout is None:
        return True
    import io

    try:
        os.fstat(sys.stdout.fileno())
    except io.UnsupportedOperation:  # a stdout with no file behind it (captured in a test): usable
        return False
    except (OSError, ValueError):  # fd 1 closed, or sys.stdout itself closed
        return True
    return False


def _main(argv=None) -> int:
    if _stdout_closed():
        # The one rule for every command and --help: output that cannot be written exits 1.
        print("arlkit: error: cannot write the output: stdout is closed", file=sys.stderr)
        return 1
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit:  # --help, --version: their text must reach stdout, or the rule below holds
            sys.stdout.flush()
            raise
        if args.command is None:
            parser.print_help()
            return 2
        code = _handle(args._command, args)
        sys.stdout.flush()  # a full disk shows here, inside the handlers below
        return code
    except _UsageError as err:
        print(str(err), file=sys.stderr)
        return 2
    except ArlkitError as err:
        print(f"arlkit: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return _interrupted()
    except SystemError as err:
        # A signal that arrives while numba's compiled code hands back a result surfaces as
        # "returned a result with an exception set", the KeyboardInterrupt as its context.
        if _caused_by_interrupt(err):
            return _interrupted()
        raise
    except MemoryError:  # an allocation within arlkit's bounds that the machine (or a ulimit) refused
        gc.collect()
        print("arlkit: error: out of memory (the system refused an allocation; ask for fewer simulations, "
              "states or runs, or raise the memory limit)", file=sys.stderr)
        return 2
    except BrokenPipeError:
        _silence_stdout()
        return 1
    except OSError as err:  # the system's refusal, e.g. stdout on a full disk (ENOSPC): one line
        if err.filename is None and err.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO):
            print(f"arlkit: error: cannot write the output: {err.strerror}", file=sys.stderr)
        else:
            where = f": {err.filename!r}" if err.filename is not None else ""
            print(f"arlkit: error: {err.strerror or err}{where}", file=sys.stderr)
        _silence_stdout()
        return 1
