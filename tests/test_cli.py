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
    from arlkit.cli.common import finite_json
    from arlkit.errors import ArlkitError

    assert json.loads(finite_json({"return": 1.5, "q": [[0.0, 2.0]]})) == {"return": 1.5, "q": [[0.0, 2.0]]}
    with pytest.raises(ArlkitError, match=r"^the run's q, v is not a finite number \(inf or nan\), which JSON cannot "
                                          r"hold; nothing was printed$"):
        finite_json({"return": 1.5, "q": [[0.0, float("inf")]], "v": {"a": float("nan")}})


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
    # A planner's part slots are listed with the preset's own defaults for their keys.
    parts = {q["key"]: q for q in data["agent"]["bamcp++"]["parts"]}
    assert parts["rollout"]["default"] == "episodic" and parts["rollout"]["default_values"] == {"learn_from": "estimates"}
    assert parts["selection"]["default_values"] == {"u_scale": "depth"}
    assert {q["key"]: q["default_values"] for q in data["agent"]["bamcp++-paper"]["parts"]}["rollout"] == {}
    assert data["agent"]["random"]["parts"] == []
    assert data["errors"] == [] or all({"plugin", "error"} <= set(e) for e in data["errors"])


# --- the core without the viewer plugin (issue 13, item 12) ---------------------------------------
_WITHOUT_VIEWER = r"""
import importlib.abc, importlib.metadata, sys

class _NoViewer(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "arlkit_viewer" or name.startswith("arlkit_viewer."):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None

sys.meta_path.insert(0, _NoViewer())
if sys.argv[1] == "uninstalled":  # as if the viewer's entry point were not installed either
    _all = importlib.metadata.entry_points
    def _entry_points(**kw):
        eps = _all(**kw)
        return type(eps)(e for e in eps if e.value.split(".")[0] != "arlkit_viewer") if kw else eps
    importlib.metadata.entry_points = _entry_points
from arlkit.cli import main
code = main(sys.argv[2:])
assert not any(m.startswith("arlkit_viewer") for m in sys.modules), "the core imported the viewer"
sys.exit(code)
"""


def _without_viewer(how, *args):
    env = dict(os.environ)
    env.pop("ARLKIT_PLUGINS", None)
    return subprocess.run([sys.executable, "-c", _WITHOUT_VIEWER, how, *args], capture_output=True, text=True,
                          timeout=120, env=env, cwd=ROOT)


@pytest.mark.slow  # CLI subprocesses with the viewer blocked
def test_the_core_runs_without_the_viewer_and_record_says_why_in_one_line(tmp_path):
    run = ["run", "--env", "bandit:trials=4", "--agent", "bamcp++:sims=200"]
    p = _without_viewer("uninstalled", *run)
    assert p.returncode == 0 and "return" in p.stdout and p.stderr == "", p.stderr
    p = _without_viewer("uninstalled", *run, "--record", str(tmp_path / "x.rrd"))
    assert p.returncode == 2 and p.stderr.splitlines() == [
        "arlkit: error: --record needs the 'rerun' observer, which the viewer plugin (arlkit_viewer) registers, "
        "and it is not installed; run without --record, or reinstall arlkit with its viewer"], p.stderr
    assert not (tmp_path / "x.rrd").exists()
    # Installed but broken: named once when the registry loads, and --record says so.
    p = _without_viewer("broken", *run, "--record", str(tmp_path / "x.rrd"))
    assert p.returncode == 2
    assert p.stderr.splitlines() == [
        "arlkit: plugin 'viewer' failed to load and was skipped: ModuleNotFoundError: No module named 'arlkit_viewer'",
        "arlkit: error: --record needs the 'rerun' observer, which the viewer plugin (arlkit_viewer) registers, and "
        "it failed to load (viewer: ModuleNotFoundError: No module named 'arlkit_viewer'); run without --record, or "
        "reinstall arlkit with its viewer"], p.stderr
    p = _without_viewer("uninstalled", "view", "x.rrd")
    assert p.returncode == 2 and "invalid choice: 'view'" in p.stderr


# --- many seeds, what ran (issue 13, items 9 and 10) ----------------------------------------------
@pytest.mark.slow  # subprocess-heavy: the same seeds in one process and over worker processes
def test_seeds_give_rows_and_a_summary_independent_of_the_worker_count(capsys):
    args = ["run", "--env", "bandit:trials=8", "--agent", "bamcp++:sims=300", "--seeds", "0-3", "--json"]
    assert main(args + ["--workers", "1"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert main(args + ["--workers", "2"]) == 0
    two = json.loads(capsys.readouterr().out)
    strip = lambda d: [{k: v for k, v in r.items() if k != "wall_s"} for r in d["rows"]]  # noqa: E731
    assert strip(one) == strip(two) and one["summary"] == two["summary"] and one["seeds"] == [0, 1, 2, 3]
    # Each row is the run with that --seed; the summary is their mean, SD (n - 1) and SE.
    import numpy as np

    singles = []
    for s in range(4):
        assert main(["run", "--env", "bandit:trials=8", "--agent", "bamcp++:sims=300", "--seed", str(s), "--json"]) == 0
        singles.append(json.loads(capsys.readouterr().out))
    assert [r["return"] for r in one["rows"]] == [s["return"] for s in singles]
    assert [r["queries"] for r in one["rows"]] == [s["queries"] for s in singles]
    ret = np.array([s["return"] for s in singles])
    summary = one["summary"]
    assert summary["mean"] == pytest.approx(ret.mean()) and summary["sd"] == pytest.approx(ret.std(ddof=1))
    assert summary["se"] == pytest.approx(ret.std(ddof=1) / 2) and summary["runs"] == 4
    assert summary["queries_mean"] == pytest.approx(np.mean([s["queries"] for s in singles]))
    # Text: a row per seed and the summary lines.
    assert main(["run", "--env", "bandit:trials=8", "--agent", "bamcp++:sims=300", "--seeds", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].endswith("seeds 0-3 (4 runs)") and len(out) == 2 + 4 + 2
    assert out[-2].startswith(f"return mean {ret.mean():.4g}  SD {ret.std(ddof=1):.4g}  SE ")


@pytest.mark.parametrize("argv, fragment", [
    (["--seeds", "5-2"], "argument --seeds: the range '5-2' is empty"),
    (["--seeds", "0"], "argument --seeds: a count must be >= 1"),
    (["--seeds", "1,1"], "argument --seeds: a seed is listed twice"),
    (["--seeds", "x"], "argument --seeds: must be a range A-B"),
    (["--seeds", "3", "--seed", "1"], "argument --seed: not allowed with argument --seeds"),
    (["--seeds", "3", "--record", "x.rrd"], "--record records one run: give --seed S instead of --seeds"),
    (["--workers", "2"], "--workers runs seeds in parallel: give --seeds as well"),
])
def test_bad_seeds_are_one_line(argv, fragment, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--env", "bandit:trials=3", "--agent", "random"] + argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and fragment in err, err
    assert not (tmp_path / "x.rrd").exists()


def test_json_holds_the_resolved_configuration_and_says_what_had_no_effect(capsys):
    assert main(["run", "--env", "late-fork:n=2", "--agent", "bamcp++:sims=200,transition_alpha=2,k=3",
                 "--episodes", "2", "--cost", "0.25", "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    warning = ("transition_alpha=2 has no effect: transitions=auto chose known-transitions for late-fork:n=2 "
               "(the environment reveals its transitions)")
    assert out["warnings"] == [warning] and captured.err == f"arlkit: warning: {warning}\n"
    cfg = out["config"]
    from arlkit.params import config_fields
    from arlkit.registry import get_registry

    agent_cls = get_registry().get("agent", "bamcp++").config
    assert set(cfg["agent"]) == {"name", "parts"} | {a.name for a in config_fields(agent_cls)}
    assert cfg["agent"]["sims"] == 200 and cfg["agent"]["name"] == "bamcp++"
    parts = cfg["agent"]["parts"]
    assert parts["expansion"] == {"name": "delayed", "k": 3} and parts["rollout"]["name"] == "episodic"
    assert parts["rollout"]["rollout_lr"] == 0.3  # defaults are written out too
    assert parts["transitions"] == {"name": "known-transitions"}
    # auto (null): the environment's per-pair prior if it has one, else 0.5 (Late Fork: 0.5)
    assert parts["rewards"] == {"name": "beta-bernoulli", "reward_alpha": None, "reward_beta": None}
    assert cfg["env"]["name"] == "late-fork" and cfg["env"]["n"] == 2
    assert cfg["horizon"] == {"steps": 6, "episodes": 2, "episode_length": 3, "query_cost": 0.25,
                              "regular_rl": False, "discount": 1.0}
    assert out["stopped_early_steps"] == 0 and out["max_nodes"] == 5_000_000
    # A key that has an effect gives no warning; --cost in regular RL does.
    assert main(["run", "--env", "late-fork:n=2,transitions=unknown", "--agent", "bamcp:sims=50,transition_alpha=2",
                 "--episodes", "1", "--json"]) == 0
    cap = capsys.readouterr()
    assert "warnings" not in json.loads(cap.out) and cap.err == ""
    # transition_alpha is a list (1, S*A or S*A*S numbers): one number is a list of one.
    assert json.loads(cap.out)["config"]["agent"]["parts"]["transitions"] == {"name": "dirichlet",
                                                                            "transition_alpha": [2.0]}
    assert main(["run", "--env", "double-loop", "--agent", "random", "--steps", "5", "--cost", "1"]) == 0
    assert "--cost has no effect: double-loop:l=4 is regular RL" in capsys.readouterr().err


def test_a_search_stopped_at_max_nodes_is_said(capsys):
    assert main(["run", "--env", "bandit:trials=5", "--agent", "bamcp:sims=2000,max_nodes=50", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stopped_early_steps"] == 3 and out["max_nodes"] == 50
    assert main(["run", "--env", "bandit:trials=5", "--agent", "bamcp:sims=2000,max_nodes=50"]) == 0
    assert ("the search stopped early at the node bound max_nodes=50 in 3 of 5 steps (steps 0, 1, 2)"
            in capsys.readouterr().out)
    assert main(["run", "--env", "bandit:trials=5", "--agent", "bamcp:sims=2000,max_nodes=50", "--seeds", "2",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["stopped_early_steps"] for r in out["rows"]] == [3, 3] and out["summary"]["stopped_early_steps"] == 6


def test_experiment_records_hold_the_resolved_configuration(tmp_path, capsys):
    assert main(["reproduce", "fig4", "--budget", "smoke", "--out", str(tmp_path / "fig4"), "--quiet",
                 "--no-report"]) == 0
    capsys.readouterr()
    records = [json.loads(line) for line in (tmp_path / "fig4" / "runs.jsonl").read_text().splitlines()]
    assert records
    for rec in records:
        cfg = rec["config"]
        assert cfg["agent"]["name"] == rec["agent_spec"].split(":")[0]
        assert cfg["horizon"]["steps"] == rec["horizon"]
        assert cfg["agent"]["parts"]["transitions"] == {"name": "known-transitions"}
        if cfg["agent"]["name"] == "bayes-optimal":  # the exact agent: no simulations, a state budget
            assert cfg["agent"]["max_states"] == 5_000_000
        else:
            assert cfg["agent"]["sims"] == 50
