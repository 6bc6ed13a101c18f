"""Fault test: Ctrl-C (SIGINT) during a long run ends `arlkit run` within 1 s, with exit
status 130 and one line on stderr, and prints no partial result.

The run is `arlkit run` as the console script runs it (``arlkit.cli.main``) in a subprocess;
a launcher line prints ``ready`` once ``arlkit.cli`` is imported, so that the signal arrives
inside ``main`` (a signal during the interpreter's own start-up is Python's, not ours). It is
sent 2 s later, when the registry is loaded and the run loop is turning: 10,000,000 steps take
minutes, so the run is still going (checked). A search is signalled once it is inside the
search instead: the launcher then also prints ``searching`` when the first compiled call of
the search returns (``wait_for="searching"``), so no fixed wait has to cover imports and a
kernel's load or compile on a slow machine."""

import os
import select
import signal
import subprocess
import sys
import time

import pytest

_LAUNCH_IMPORT = "import sys\nfrom arlkit.cli import main\n"
_LAUNCH_RUN = "print('ready', file=sys.stderr, flush=True)\nsys.exit(main(sys.argv[1:]))\n"
LAUNCH = _LAUNCH_IMPORT + _LAUNCH_RUN
#: LAUNCH that also prints "searching" once the first compiled call of a search has returned.
LAUNCH_SEARCHING = (_LAUNCH_IMPORT
                    + "import arlkit.search.search_agent as _sa\n"
                      "_first = _sa.SearchPlanner._run\n"
                      "def _run(self, *args):\n"
                      "    done = _first(self, *args)\n"
                      "    if _sa.SearchPlanner._run is _run:\n"
                      "        _sa.SearchPlanner._run = _first\n"
                      "        print('searching', file=sys.stderr, flush=True)\n"
                      "    return done\n"
                      "_sa.SearchPlanner._run = _run\n"
                    + _LAUNCH_RUN)


def _read_line(p, timeout: float) -> str:
    """The next line of ``p``'s unbuffered stderr, or what came of it within ``timeout``
    seconds. Read a byte at a time, so that nothing after the line is taken from the pipe
    (a buffered reader could hold the next line where ``select`` does not see it)."""
    deadline, line = time.monotonic() + timeout, b""
    while not line.endswith(b"\n"):
        ready, _, _ = select.select([p.stderr], [], [], max(0.0, deadline - time.monotonic()))
        byte = os.read(p.stderr.fileno(), 1) if ready else b""
        if not byte:
            break
        line += byte
    return line.decode()


def interrupt(argv, *, after: float, sig=signal.SIGINT, timeout: float = 60, wait_for: str = "ready",
              wait: float = 240):
    """Start ``arlkit argv`` through LAUNCH, wait (up to ``wait`` seconds) for its line
    ``wait_for`` ("ready": arlkit is imported; "searching": the first compiled call of a
    search has returned), send ``sig`` ``after`` seconds later and wait for the exit:
    ``(returncode, stdout, stderr after the awaited line, seconds from the signal to the exit)``."""
    launch = LAUNCH if wait_for == "ready" else LAUNCH_SEARCHING
    p = subprocess.Popen([sys.executable, "-c", launch] + list(argv), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, bufsize=0)
    try:
        assert _read_line(p, wait) == "ready\n"
        if wait_for != "ready":
            line = _read_line(p, wait)
            assert line == f"{wait_for}\n", f"waited for {wait_for!r}, got {line!r}"
        time.sleep(after)
        assert p.poll() is None, "the command ended before the signal"
        sent = time.monotonic()
        p.send_signal(sig)
        out, err = (b.decode() for b in p.communicate(timeout=timeout))
        elapsed = time.monotonic() - sent
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    return p.returncode, out, err, elapsed


@pytest.mark.parametrize("agent", ["random:query_prob=0.5", "mcch"])  # mcch: a q-learner plus a heuristic
def test_ctrl_c_during_a_long_run_exits_130_within_1_s_with_one_line(agent):
    code, out, err, elapsed = interrupt(["run", "--env", "bandit", "--episodes", "10000000", "--agent", agent,
                                         "--json"], after=2.0, timeout=30)
    assert code == 130, (code, err)
    assert err.splitlines() == ["arlkit: interrupted"], err
    assert out == ""
    assert elapsed < 1.0, f"exited {elapsed:.2f} s after SIGINT"


# --- SIGTERM on every command (issue 26, item 13) -------------------------------------------------
LONG_COMMANDS = {
    "run": ["run", "--env", "bandit", "--episodes", "10000000", "--agent", "random", "--json"],
    "run-seeds": ["run", "--env", "bandit", "--episodes", "100000", "--agent", "random", "--seeds", "50", "--json"],
    "evaluate": ["evaluate", "--env", "bandit", "--agent", "random", "--draws", "100000", "--quiet"],
    "bench": ["bench", "--quick", "--sims", "50", "--repeats", "1", "--nojit-sims", "60000", "--json"],
    "compare": ["compare", "--env", "bandit", "--episodes", "10000000", "--agent", "random", "--agent",
                "random:query_prob=0.5", "--json"],
}


@pytest.mark.slow  # subprocess-heavy: one CLI process per command, each signalled mid-run
@pytest.mark.parametrize("name", sorted(LONG_COMMANDS))
def test_sigterm_stops_every_command_with_one_line_and_exit_130(name):
    code, out, err, _ = interrupt(LONG_COMMANDS[name], after=3.0, sig=signal.SIGTERM, timeout=60)
    lines = [line for line in err.splitlines() if not line.startswith("bench: ")]  # bench's progress lines
    assert code == 130, (code, err)
    assert lines == ["arlkit: interrupted"], err
    assert out == ""


def _children_running(pid: int, needle: str) -> list[int]:
    """Processes whose command line holds ``needle`` and whose parent is ``pid`` or init (orphans)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as fh:
                cmd = fh.read().replace(b"\0", b" ").decode(errors="replace")
            with open(f"/proc/{entry}/stat", "rb") as fh:
                fields = fh.read().rsplit(b")", 1)[1].split()
        except OSError:
            continue
        if needle in cmd and fields[0] != b"Z" and int(fields[1]) in (pid, 1):
            found.append(int(entry))
    return found


@pytest.mark.skipif(not os.path.exists("/proc/self/stat"), reason="finds the child in /proc (Linux)")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_bench_no_jit_child_dies_with_its_parent(sig):
    """``bench``'s JIT-disabled search runs in a child process: it must end when bench ends,
    by SIGTERM or by ``kill -9`` (issue 26, item 10), not run on under init."""
    needle = "_nojit_child"
    p = subprocess.Popen([sys.executable, "-c", LAUNCH] + LONG_COMMANDS["bench"], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240  # the JIT part first: compiles unless the kernel cache is warm
        while time.monotonic() < deadline and not _children_running(p.pid, needle):
            assert p.poll() is None, "bench ended before its no-JIT child started"
            time.sleep(0.2)
        assert _children_running(p.pid, needle), "no no-JIT child seen"
        time.sleep(1.0)
        p.send_signal(sig)
        p.wait(timeout=60)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and _children_running(p.pid, needle):
            time.sleep(0.2)
        left = _children_running(p.pid, needle)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"the no-JIT child outlived bench ({sig!r})"


# --- Ctrl-C during a long-horizon search (issue 26, item 9) ---------------------------------------
DEEP_SEARCHES = {
    "bamcp-bandit-10M": ["--env", "bandit", "--episodes", "10000000", "--agent", "bamcp:sims=1000"],
    "bamcp++-random-mdp-1M": ["--env", "random-mdp:steps=1000000", "--agent", "bamcp++"],
}


@pytest.mark.slow  # subprocess-heavy: a CLI process per search, interrupted mid-search
@pytest.mark.parametrize("name", sorted(DEEP_SEARCHES))
def test_ctrl_c_during_a_deep_search_exits_within_1_s(name):
    """A simulation here is up to 10^7 simulated transitions: the compiled chunks must be
    sized by transitions, not by a fixed count of simulations, for Ctrl-C to be seen."""
    spec = DEEP_SEARCHES[name]
    # 0.5 s after the first compiled call returned: inside a later one
    code, out, err, elapsed = interrupt(["run"] + spec + ["--json"], after=0.5, timeout=300, wait_for="searching")
    assert code == 130, (code, err)
    assert err.splitlines() == ["arlkit: interrupted"], err
    assert elapsed < 1.0, f"exited {elapsed:.2f} s after SIGINT"


def test_an_interrupt_inside_numba_s_dispatcher_is_still_one_line(monkeypatch, capsys):
    """A signal that lands while numba hands back a compiled result surfaces as SystemError
    ("returned a result with an exception set") with the KeyboardInterrupt as its cause; seen
    once in four SIGTERMs of 'arlkit evaluate' while it loaded its kernels."""
    import arlkit.cli as cli

    def interrupted_in_numba(command, args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as err:
            raise SystemError("CPUDispatcher(<function forward>) returned a result with an exception set") from err

    monkeypatch.setattr(cli, "_handle", interrupted_in_numba)
    assert cli.main(["plugins"]) == 130
    assert capsys.readouterr().err.splitlines() == ["arlkit: interrupted"]

    def a_real_system_error(command, args):
        raise SystemError("a bug")

    monkeypatch.setattr(cli, "_handle", a_real_system_error)
    with pytest.raises(SystemError):
        cli.main(["plugins"])
