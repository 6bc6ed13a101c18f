"""Fault test: Ctrl-C (SIGINT) during a long run ends `arlkit run` within 1 s, with exit
status 130 and one line on stderr, and prints no partial result.

The run is `arlkit run` as the console script runs it (``arlkit.cli.main``) in a subprocess;
a launcher line prints ``ready`` once ``arlkit.cli`` is imported, so that the signal arrives
inside ``main`` (a signal during the interpreter's own start-up is Python's, not ours). It is
sent 2 s later, when the registry is loaded and the run loop is turning: 10,000,000 steps take
minutes, so the run is still going (checked)."""

import signal
import subprocess
import sys
import time

import pytest

LAUNCH = ("import sys\n"
          "from arlkit.cli import main\n"
          "print('ready', file=sys.stderr, flush=True)\n"
          "sys.exit(main(sys.argv[1:]))\n")


@pytest.mark.parametrize("agent", ["random:query_prob=0.5", "mcch"])  # mcch: a q-learner plus a heuristic
def test_ctrl_c_during_a_long_run_exits_130_within_1_s_with_one_line(agent):
    cmd = [sys.executable, "-c", LAUNCH, "run", "--env", "bandit", "--episodes", "10000000", "--agent", agent,
           "--json"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stderr.readline() == "ready\n"
        time.sleep(2.0)
        assert p.poll() is None, "the run ended before it could be interrupted"
        sent = time.monotonic()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
        elapsed = time.monotonic() - sent
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 130, (p.returncode, err)
    assert err.splitlines() == ["arlkit: interrupted"], err
    assert out == ""
    assert elapsed < 1.0, f"exited {elapsed:.2f} s after SIGINT"
