"""Fault injection for ``arlkit reproduce``: kill -9, two writers, a read-only folder, a full
disk, Ctrl-C under Ray, an unreachable Ray cluster.

What must hold after every fault: no finished record is lost or duplicated (every complete
line written before a fault is still there, byte for byte, and no key appears twice), no
process is left behind after the parent's death (checked by scanning ``/proc`` for the
session the command ran in), the command says what happened in one line, and rerunning the
command completes the experiment. Faults happen at seeded random moments (the seed is in
every assertion message). ``ARLKIT_FUZZ=long`` repeats the kill -9 test at more moments
and adds the slower Ray scenarios.
"""

from __future__ import annotations

import errno
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from arlkit.cli import main
from arlkit.experiments import reproduce

LONG = os.environ.get("ARLKIT_FUZZ") == "long"
needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="finding left-over processes scans /proc (Linux)")
CLI = [sys.executable, "-c", "import sys; from arlkit.cli import main; sys.exit(main())"]
# Every test here starts CLI processes and kills, starves or interrupts them (about 4 minutes
# in all): run with --slow, as .ci/run does.
pytestmark = pytest.mark.slow


# 24 runs of about 0.15 s each (a random agent over 8,000 bandit trials: no compiled search,
# so the test needs no kernel cache), two groups so that keys differ in more than the repeat.
SLOW = """
name = "faults"
record = ["queried"]
[vars]
runs = 12
[[groups]]
name = "bandit"
env = "bandit:p=0.2;0.8"
episodes = 8000
runs = "{runs}"
[[groups]]
name = "fork"
env = "late-fork:n=2"
episodes = 2500
runs = "{runs}"
[[agents]]
name = "random"
spec = "random:query_prob=0.1"
"""
PLANNED = 24


@pytest.fixture
def slow(tmp_path) -> Path:
    p = tmp_path / "faults.toml"
    p.write_text(SLOW)
    return p


# --- helpers -------------------------------------------------------------------------------
def _session_of(pid: str) -> int | None:
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return int(fh.read().rsplit(b")", 1)[1].split()[3])
    except (OSError, IndexError, ValueError):
        return None


def left_in_session(sid: int) -> list[str]:
    """The command lines of the processes still in session ``sid`` (zombies included)."""
    out = []
    for pid in os.listdir("/proc"):
        if pid.isdigit() and _session_of(pid) == sid:
            try:
                out.append(Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()[:100] or pid)
            except OSError:
                pass
    return out


def wait_until_gone(sid: int, timeout: float) -> list[str]:
    deadline = time.time() + timeout
    while time.time() < deadline:
        left = left_in_session(sid)
        if not left:
            return []
        time.sleep(0.1)
    return left_in_session(sid)


def start(argv: list[str], **kw) -> subprocess.Popen:
    """A CLI subprocess in its own session, with Ctrl-C at its default (as in a terminal)."""
    return subprocess.Popen(CLI + argv, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **kw)


def complete_lines(path: Path) -> list[bytes]:
    """The complete lines of a results file (a torn last line is what a kill may leave)."""
    if not path.exists():
        return []
    data = path.read_bytes()
    return data[:data.rfind(b"\n") + 1].splitlines() if b"\n" in data else []


def keys(lines: list[bytes]) -> list[str]:
    return [json.loads(line)["key"] for line in lines]


def check_file(jsonl: Path, before: list[bytes], why: str) -> list[bytes]:
    """Every record on file before is still there, in place; each line parses; no key twice."""
    now = complete_lines(jsonl)
    assert now[:len(before)] == before, f"{why}: finished records changed"
    ks = keys(now)
    assert len(ks) == len(set(ks)), f"{why}: a key was written twice"
    return now


def can_mount() -> bool:
    if os.geteuid() != 0 or not shutil.which("unshare"):
        return False
    return subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=4k tmpfs /mnt"],
                          capture_output=True).returncode == 0


# --- kill -9 --------------------------------------------------------------------------------
@needs_proc
@pytest.mark.parametrize("workers", [1, 2])
def test_kill_9_at_random_moments_loses_nothing_and_leaves_no_process(slow, tmp_path, workers):
    out = tmp_path / f"w{workers}"
    jsonl = out / "runs.jsonl"
    rng = random.Random(1400 + workers)
    before: list[bytes] = []
    for attempt in range(4 if LONG else 2):
        delay = rng.uniform(1.0, 3.0)  # start-up takes about a second: some kills land before any run
        why = f"workers={workers}, attempt {attempt}, kill -9 after {delay:.2f} s (seed {1400 + workers})"
        proc = start(["reproduce", str(slow), "--out", str(out), "--workers", str(workers), "--quiet",
                      "--no-report"])
        time.sleep(delay)
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=30)
        left = wait_until_gone(proc.pid, timeout=10)
        assert not left, f"{why}: left running: {left}"
        before = check_file(jsonl, before, why)
    s = reproduce(slow, out=out, budget="paper", progress=False, report=False)
    assert s["skipped"] == len(before) and s["ran"] == PLANNED - len(before)
    final = check_file(jsonl, before, "resume")
    assert len(final) == PLANNED


# --- two processes at once ------------------------------------------------------------------
def test_a_second_writer_is_refused_with_and_without_fresh(slow, tmp_path):
    out = tmp_path / "two"
    jsonl = out / "runs.jsonl"
    first = start(["reproduce", str(slow), "--out", str(out), "--workers", "2", "--quiet", "--no-report"])
    deadline = time.time() + 60
    while time.time() < deadline and first.poll() is None and len(complete_lines(jsonl)) < 2:
        time.sleep(0.05)
    if first.poll() is not None:
        pytest.skip("the first command finished before the second could start")
    # Stopped (with its workers) while it holds the folder, so the first cannot finish before
    # the second command's interpreter has started, however fast the machine.
    os.killpg(first.pid, signal.SIGSTOP)
    try:
        for extra in ([], ["--fresh"]):
            second = subprocess.run(CLI + ["reproduce", str(slow), "--out", str(out), "--quiet", "--no-report"]
                                    + extra, capture_output=True, text=True, timeout=60)
            assert second.returncode == 2, second.stderr
            err = second.stderr.strip()
            assert len(err.splitlines()) == 1 and "being written by another process" in err, (extra, err)
    finally:
        os.killpg(first.pid, signal.SIGCONT)
    _, err1 = first.communicate(timeout=120)
    assert first.returncode == 0, err1
    lines = check_file(jsonl, [], "after both")
    assert len(lines) == PLANNED
    assert not list(out.glob("*.old")), "the refused --fresh moved a file"


# --- a read-only output folder --------------------------------------------------------------
def _readonly_runner(folders: list[Path]):
    """Run the CLI with ``folders`` read-only: by permissions for a normal user; for root
    (whom permissions do not stop) through a read-only bind mount in a private mount
    namespace."""
    if os.geteuid() != 0:
        for f in folders:
            for p in [f, *f.rglob("*")]:
                p.chmod(p.stat().st_mode & ~0o222)

        def run(argv):
            return subprocess.run(CLI + argv, capture_output=True, text=True, timeout=120)
        return run
    if not can_mount():
        pytest.skip("running as root without permission to mount: a read-only folder cannot be made here")
    binds = " && ".join(f"mount --bind {f} {f} && mount -o remount,bind,ro {f}" for f in folders)

    def run(argv):
        cmd = " ".join(f"'{a}'" for a in CLI + argv)
        return subprocess.run(["unshare", "-m", "sh", "-c", f"{binds} && exec {cmd}"], capture_output=True,
                              text=True, timeout=120)
    return run


def test_a_read_only_output_folder_gives_one_line(slow, tmp_path):
    done = tmp_path / "done"
    reproduce(slow, out=done, budget="paper", progress=False, report=False, groups=["fork"])
    empty = tmp_path / "empty"
    empty.mkdir()
    run = _readonly_runner([done, empty])
    cases = {
        "new run": (["reproduce", str(slow), "--out", str(empty / "new"), "--quiet"], 2, "cannot create the folder"),
        "resume": (["reproduce", str(slow), "--out", str(done), "--quiet"], 2, "cannot"),
        "report": (["report", str(done)], 2, "cannot write"),
        "dry run": (["reproduce", str(slow), "--out", str(done), "--dry-run"], 0, ""),
    }
    for name, (argv, code, needle) in cases.items():
        r = run(argv)
        assert r.returncode == code, (name, r.stderr)
        err = r.stderr.strip()
        assert len(err.splitlines()) <= 1 and "Traceback" not in err and needle in err, (name, err)
    assert "12 already in" in run(cases["dry run"][0]).stdout


# --- a full disk ----------------------------------------------------------------------------
def test_a_full_disk_keeps_every_complete_record_and_resume_completes(slow, tmp_path, monkeypatch, capsys):
    """The disk fills while the fifth record is written (simulated: the write fails with
    ENOSPC after part of the line went out)."""
    import arlkit.experiments.store as store

    real = store._write
    writes = []

    def full_disk(fd, data):
        writes.append(1)
        if len(writes) == 5:
            real(fd, bytes(data[:7]))  # part of the line reaches the disk, then it is full
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, data)

    monkeypatch.setattr(store, "_write", full_disk)
    out = tmp_path / "full"
    assert main(["reproduce", str(slow), "--out", str(out), "--quiet", "--no-report"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "No space left on device (the disk is full)" in err, err
    assert "4 finished runs are kept" in err
    data = (out / "runs.jsonl").read_bytes()
    assert data.endswith(b"\n") and len(data.splitlines()) == 4  # the torn line was taken back
    monkeypatch.setattr(store, "_write", real)
    s = reproduce(slow, out=out, budget="paper", progress=False, report=False)
    assert s["skipped"] == 4 and len(check_file(out / "runs.jsonl", data.splitlines(), "resume")) == PLANNED


@pytest.mark.skipif(not can_mount(), reason="needs root and mount permission for a tiny tmpfs (the simulated "
                                            "full disk above runs everywhere)")
def test_a_real_full_disk_tmpfs(slow, tmp_path):
    """The same on a real 100 KB tmpfs (a bandit record with its per-step query flags is
    about 24 KB)."""
    exp = tmp_path / "big.toml"
    exp.write_text(SLOW)
    mnt, keep = tmp_path / "mnt", tmp_path / "kept"
    mnt.mkdir()
    keep.mkdir()
    cmd = " ".join(f"'{a}'" for a in CLI + ["reproduce", str(exp), "--out", str(mnt / "out"), "--quiet",
                                            "--no-report"])
    script = (f"mount -t tmpfs -o size=100k tmpfs {mnt} && {{ {cmd}; echo $? > {keep}/rc; }} 2> {keep}/err; "
              f"cp {mnt}/out/runs.jsonl {keep}/")
    subprocess.run(["unshare", "-m", "sh", "-c", script], timeout=120, check=True)
    assert (keep / "rc").read_text().strip() == "2"
    err = (keep / "err").read_text().strip()
    assert len(err.splitlines()) == 1 and "No space left on device" in err, err
    lines = check_file(keep / "runs.jsonl", [], "full tmpfs")
    assert 0 < len(lines) < PLANNED and (keep / "runs.jsonl").read_bytes().endswith(b"\n")
    out = tmp_path / "resumed"
    out.mkdir()
    shutil.copy(keep / "runs.jsonl", out / "runs.jsonl")
    s = reproduce(exp, out=out, budget="paper", progress=False, report=False)
    assert s["skipped"] == len(lines) and len(check_file(out / "runs.jsonl", lines, "resume")) == PLANNED


# --- Ray ------------------------------------------------------------------------------------
def test_unreachable_or_malformed_ray_address_gives_one_line_quickly(slow, tmp_path, monkeypatch, capsys):
    pytest.importorskip("ray")
    monkeypatch.setenv("ARLKIT_RAY_TIMEOUT", "5")
    for address, needle in (("127.0.0.1:1", "cannot reach the Ray cluster"), ("foo:bar", "is not a Ray address"),
                            ("::::", "is not a Ray address"), ("ray://:5", "is not a Ray address")):
        monkeypatch.setenv("RAY_ADDRESS", address)
        started = time.perf_counter()
        assert main(["reproduce", str(slow), "--out", str(tmp_path / "r"), "--executor", "ray", "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err, (address, err)
        assert time.perf_counter() - started < 10


def _ray_signal(slow, tmp_path, sig, to_group: bool):
    pytest.importorskip("ray")
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    out = tmp_path / "ray"
    proc = start(["reproduce", str(slow), "--out", str(out), "--executor", "ray", "--workers", "2", "--quiet",
                  "--no-report", "--set", "runs=200"], env=env)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and len(complete_lines(out / "runs.jsonl")) < 2:
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()[1]
    lines = complete_lines(out / "runs.jsonl")
    (os.killpg if to_group else os.kill)(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["arlkit: interrupted"], err  # no C++ backtrace, no segfault
    left = wait_until_gone(proc.pid, timeout=15)
    assert not left, f"left running after a clean shutdown: {left}"
    check_file(out / "runs.jsonl", lines, "after the interrupt")


@needs_proc
def test_sigterm_under_ray_shuts_ray_down_cleanly(slow, tmp_path):
    # Ray's C++ SIGTERM handler used to print a backtrace here instead of a clean shutdown.
    _ray_signal(slow, tmp_path, signal.SIGTERM, to_group=False)


@needs_proc
@pytest.mark.skipif(not LONG, reason="slow (a second local Ray); runs with ARLKIT_FUZZ=long")
def test_ctrl_c_under_ray_shuts_ray_down_cleanly(slow, tmp_path):
    _ray_signal(slow, tmp_path, signal.SIGINT, to_group=True)  # a terminal's Ctrl-C reaches the whole group


# --- a folder arlkit did not create (issue 26, item 1) --------------------------------------
TINY = """
name = "tiny"
[vars]
runs = 2
[[groups]]
name = "bandit"
env = "bandit:p=0.2;0.8"
episodes = 3
runs = "{runs}"
[[agents]]
name = "random"
spec = "random:query_prob=0.5"
"""


@pytest.fixture
def tiny(tmp_path) -> Path:
    p = tmp_path / "tiny.toml"
    p.write_text(TINY)
    return p


def _cli(argv, capsys):
    capsys.readouterr()
    code = main(argv)
    return code, capsys.readouterr().err


@pytest.mark.parametrize("fresh", [[], ["--fresh"]])
def test_out_at_a_folder_arlkit_did_not_create_is_refused_and_nothing_changes(tiny, tmp_path, capsys, fresh):
    mine = tmp_path / "m"
    mine.mkdir()
    (mine / "report.md").write_text("notes\n")
    (mine / "experiment.json").write_text('{"mine": 1}\n')
    before = {p.name: p.read_bytes() for p in mine.iterdir()}
    for argv in (["reproduce", str(tiny), "--out", str(mine), "--quiet"] + fresh,
                 ["reproduce", str(tiny), "--out", str(mine), "--dry-run"] + fresh):
        code, err = _cli(argv, capsys)
        assert code == 2 and len(err.splitlines()) == 1, err
        assert "holds files arlkit did not write" in err and "'experiment.json'" in err, err
    assert {p.name: p.read_bytes() for p in mine.iterdir()} == before


def test_report_out_at_a_folder_arlkit_did_not_create_is_refused(tiny, tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["reproduce", str(tiny), "--out", str(out), "--quiet", "--no-report"]) == 0
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.md").write_text("notes\n")
    code, err = _cli(["report", str(out), "--out", str(mine)], capsys)
    assert code == 2 and "holds files arlkit did not write ('report.md')" in err, err
    assert (mine / "report.md").read_text() == "notes\n"
    # A folder holding only someone's runs.jsonl takes its report; one holding their report.md too does not.
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    (theirs / "runs.jsonl").write_bytes((out / "runs.jsonl").read_bytes())
    assert main(["report", str(theirs)]) == 0 and (theirs / "report.md").exists()
    other = tmp_path / "other"
    other.mkdir()
    (other / "runs.jsonl").write_bytes((out / "runs.jsonl").read_bytes())
    (other / "report.md").write_text("notes\n")
    code, err = _cli(["report", str(other)], capsys)
    assert code == 2 and "the results folder" in err, err
    assert (other / "report.md").read_text() == "notes\n"


def test_an_empty_folder_or_an_arlkit_folder_is_used_and_fresh_sets_aside_all_it_replaces(tiny, tmp_path, capsys):
    out = tmp_path / "empty"
    out.mkdir()
    assert main(["reproduce", str(tiny), "--out", str(out), "--quiet", "--no-rerun", "--no-plots"]) == 0
    assert (out / ".arlkit-results").exists()
    written = {p.name: p.read_bytes() for p in out.iterdir() if p.name in ("report.md", "report.json",
                                                                            "experiment.json")}
    assert set(written) == {"report.md", "report.json", "experiment.json"}
    # With no runs.jsonl at all, --fresh still sets aside the report and experiment.json.
    (out / "runs.jsonl").unlink()
    assert main(["reproduce", str(tiny), "--out", str(out), "--quiet", "--no-report", "--fresh"]) == 0
    # NAME.STAMP.SUFFIX.old -> NAME.SUFFIX, and the bytes it held
    old = {p.name.split(".")[0] + "." + p.name.split(".")[-2]: p.read_bytes() for p in out.glob("*.old")}
    assert old == written, sorted(p.name for p in out.glob("*.old"))
    assert not (out / "report.md").exists() and not (out / "report.json").exists()


def test_demo_out_at_a_folder_arlkit_did_not_create_is_refused(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "bandit-bamcp++.rrd").write_bytes(b"my own recording")
    code, err = _cli(["demo", "--out", str(mine), "--quiet", "--no-figure", "--seeds", "1", "--sims", "10"], capsys)
    assert code == 2 and "holds files arlkit did not write ('bandit-bamcp++.rrd')" in err, err
    assert (mine / "bandit-bamcp++.rrd").read_bytes() == b"my own recording"
