"""The ``arlkit`` console script, run as a user runs it (in a subprocess)."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from arlkit.cli import main

ROOT = Path(__file__).resolve().parents[1]
_SCRIPT = Path(sys.executable).with_name("arlkit")
ARLKIT = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "arlkit.cli"]


def arlkit(*args, plugins=None):
    env = dict(os.environ)
    env.pop("ARLKIT_PLUGINS", None)
    if plugins is not None:
        env["ARLKIT_PLUGINS"] = plugins
    return subprocess.run(ARLKIT + list(args), capture_output=True, text=True, timeout=120, env=env, cwd=ROOT)


def run_json(*args):
    p = arlkit("run", *args, "--json")
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_optimal_on_late_fork_returns_the_number_of_episodes():
    out = run_json("--env", "late-fork:n=4", "--agent", "optimal", "--episodes", "30")
    assert out["return"] == 30 and out["queries"] == 0 and out["steps"] == 150
    assert out["env"] == "late-fork:n=4" and out["agent"] == "optimal" and out["seed"] == 0
    assert isinstance(out["wall_s"], float) and out["wall_s"] >= 0


def test_random_is_clearly_lower_and_the_seed_fixes_the_output():
    args = ("--env", "late-fork:n=4", "--agent", "random:query_prob=0.3", "--episodes", "30", "--seed", "5")
    a, b = run_json(*args), run_json(*args)
    # The same seed gives the same run; only the wall time may differ.
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b
    # Random earns Binomial(30, 1/2) at the fork (mean 15, sd 2.7) and pays 0.5 per query.
    assert a["return"] == a["earned"] - 0.5 * a["queries"]
    assert a["return"] < 25 and a["queries"] > 0
    c = run_json("--env", "late-fork:n=4", "--agent", "random:query_prob=0.3", "--episodes", "30", "--seed", "6")
    c.pop("wall_s")
    assert c != a


def test_text_output():
    p = arlkit("run", "--env", "late-fork:n=4", "--agent", "optimal-minus-queries:k=2", "--episodes", "30")
    assert p.returncode == 0, p.stderr
    assert "return 29" in p.stdout and "2 queries at c=0.5" in p.stdout and "steps 150" in p.stdout


@pytest.mark.parametrize("args, names", [
    (("--env", "late-fork:n=-1", "--agent", "optimal"), ["late-fork", "n must be", ">= 1", "-1"]),
    (("--env", "late-fork:n=4", "--agent", "nosuch"), ["unknown agent 'nosuch'", "optimal", "random"]),
    (("--env", "bandit:p=1.5", "--agent", "random"), ["bandit", "p must be", "<= 1.0", "1.5"]),
    (("--env", "bandit", "--agent", "random", "--cost", "-1"), ["--cost", ">= 0", "-1"]),
])
def test_bad_input_exits_2_with_one_line(args, names):
    p = arlkit("run", *args, plugins="")
    assert p.returncode == 2
    lines = p.stderr.splitlines()
    assert len(lines) == 1, p.stderr
    for name in names:
        assert name in lines[0]
    assert p.stdout == ""


@pytest.mark.parametrize("argv, fragment", [
    (["run", "--env", "double-loop", "--agent", "optimal", "--episodes", "3"], "continuing task: give steps"),
    (["run", "--env", "late-fork", "--agent", "optimal", "--episodes", "0"], "--episodes: must be an integer >= 1"),
    (["run", "--env", "late-fork", "--agent", "optimal", "--episodes", "2", "--steps", "3"], "not allowed with"),
    (["run", "--env", "late-fork", "--agent", "optimal", "--seed", "-3"], "--seed: must be an integer >= 0"),
    (["run", "--agent", "optimal"], "--env"),
    (["run", "--env", "late-fork:n=4", "--agent", "optimal", "--cost", "lots"], "--cost: must be a number"),
    (["run", "--env", "file:path=/no/such/file.toml", "--agent", "optimal"], "no such file"),
    (["run", "--env", "late-fork:colour=red", "--agent", "optimal"], "accepted keys: n=2"),
    (["frobnicate"], "invalid choice"),
    # Bounds that say why (issue 14): none of these allocates anything before it is refused.
    (["run", "--env", "bandit", "--agent", "bamcp:sims=10", "--episodes", "1000000000"],
     "1,000,000,000 episodes of 1 step makes 1,000,000,000 steps, more than the 10,000,000 a run may take "
     "(arlkit.limits.MAX_STEPS"),
    (["run", "--env", "double-loop", "--agent", "random", "--steps", "1" + "0" * 400],
     "about 10^400 steps are more than the 10,000,000 a run may take"),
    (["run", "--env", "bandit", "--agent", "random", "--episodes", "7" * 5000],
     "--episodes: must be an integer >= 1, got '7777777777"),
    (["run", "--env", "late-fork:episodes=" + "1" + "0" * 400, "--agent", "random"],
     "late-fork: episodes must be an integer, >= 1 and <= 10000000, got 10000000000"),
    (["run", "--env", "late-fork:n=1000000", "--agent", "random"],
     "late-fork: the transition table [S, A, S] = [1,000,001, 2, 1,000,001] would take 16 TB, more than the "
     "128 MiB arlkit allows per array"),
    (["run", "--env", "double-loop:l=1000000", "--agent", "random"], "double-loop: the transition table"),
    (["run", "--env", "random-mdp:states=1000000", "--agent", "random"], "would take 24 TB"),
    (["run", "--env", "random-mdp:steps=2000000", "--agent", "optimal"],
     "optimal: its Q table [horizon, S, A] = [2,000,000, 5, 3] would take 240 MB, more than the 128 MiB"),
    (["run", "--env", "bandit", "--agent", "random", "--cost", "1e300"],
     "cost must be a number >= 0 and <= 1,000,000 (arlkit.limits.MAX_MAGNITUDE, so that no return overflows)"),
    (["run", "--env", "file", "--agent", "random"], "file: key 'path' is required"),
    (["run", "--env", "bandit", "--agent", "random", "--record", ""], "--record: needs a file name"),
    (["run", "--env", "bandit", "--agent", "random", "--record", "/dev/full"],
     "cannot write recording '/dev/full': No space left on device"),
    (["run", "--env", "bandit", "--agent", "random", "--observer", "rerun:path=/no/such/dir/x.rrd"],
     "cannot write recording '/no/such/dir/x.rrd': No such file or directory"),
])
def test_more_bad_input(argv, fragment, capsys):
    if "/dev/full" in argv and not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this platform")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and fragment in err, err


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full on this platform")
def test_stdout_on_a_full_device_is_one_line():
    with open("/dev/full", "w") as full:
        p = subprocess.run(ARLKIT + ["run", "--env", "bandit", "--agent", "random"], stdout=full,
                           stderr=subprocess.PIPE, text=True, timeout=120, cwd=ROOT)
    assert p.returncode == 1
    assert p.stderr.splitlines() == ["arlkit: error: cannot write the output: No space left on device"], p.stderr


def test_a_non_finite_result_is_refused_not_printed_as_infinity():
    from arlkit.cli import _finite_json
    from arlkit.errors import ArlkitError

    assert json.loads(_finite_json({"return": 1.5, "q": [[0.0, 2.0]]})) == {"return": 1.5, "q": [[0.0, 2.0]]}
    with pytest.raises(ArlkitError, match=r"^the run's q, v is not a finite number \(inf or nan\), which JSON cannot "
                                          r"hold; nothing was printed$"):
        _finite_json({"return": 1.5, "q": [[0.0, float("inf")]], "v": {"a": float("nan")}})


def test_the_largest_reward_scale_and_cost_give_finite_json(tmp_path):
    # The bounds keep every result finite: scale 10^6 on every step and cost 10^6 on every query.
    path = tmp_path / "big.json"
    path.write_text(json.dumps({"num_actions": [1], "transitions": [[[1.0]]], "reward_means": [[1.0]],
                                "reward_scale": [[1e6]], "query_cost": 1e6, "episode_length": 1}))
    out = run_json("--env", f"file:path={path}", "--agent", "random:query_prob=1", "--episodes", "1000")
    assert out["earned"] == 1e9 and out["return"] == 0.0 and out["queries"] == 1000


def test_file_environment_from_the_docs():
    out = run_json("--env", "file:path=docs/example_problem.toml", "--agent", "optimal")
    assert out["steps"] == 40 and out["queries"] == 0
    assert 0 <= out["earned"] <= 40 and out["earned"] == out["return"]


def _plugins_text(text):
    """{kind: {name: plugin}} from the text listing."""
    listing, kind = {}, None
    for line in text.splitlines():
        if re.match(r"^\S.*:$", line):
            kind = line[:-1]
            listing[kind] = {}
        m = re.match(r"^  (\S+)  \[plugin: ([^\]]+)\]", line)
        if m:
            listing[kind][m.group(1)] = m.group(2)
    return listing


BUILTINS = {
    "environments": ("environments", ["bandit", "late-fork", "early-fork", "double-loop", "random-mdp", "file"]),
    "beliefs": ("beliefs", ["beta-bernoulli", "dirichlet", "known-rewards", "known-transitions"]),
    "agents": ("baselines", ["random", "optimal", "optimal-minus-queries"]),
}


def test_plugins_lists_every_builtin_under_its_plugin():
    p = arlkit("plugins")
    assert p.returncode == 0, p.stderr
    listing = _plugins_text(p.stdout)
    for kind, (plugin, names) in BUILTINS.items():
        for name in names:
            assert listing[kind].get(name) == plugin, (kind, name, listing.get(kind))
    # Parameters are listed with their defaults and allowed ranges.
    assert "      n=2  (an integer, >= 1)" in p.stdout
    assert "      k=3  (an integer, >= 0)" in p.stdout


def test_plugins_json():
    p = arlkit("plugins", "--json")
    assert p.returncode == 0, p.stderr
    data = json.loads(p.stdout)
    for kind, (plugin, names) in BUILTINS.items():
        for name in names:
            assert data[kind[:-1]][name]["plugin"] == plugin
    params = {q["key"]: q for q in data["environment"]["bandit"]["parameters"]}
    assert params["p"]["default"] == "0.2;0.8" and "<= 1.0" in params["p"]["allowed"]
    assert data["errors"] == [] or all({"plugin", "error"} <= set(e) for e in data["errors"])
